"""The paper's headline claims, computed from our leaderboard rows (one setting at a time).

The paper (section 7, Fig. 9) says PhyPlan's regret is 45 % lower than that of the best
control-only baseline (DQN), that against MBPO it is 3x faster with 70 % lower regret, and
reports success rates; its abstract adds a 45 % higher success rate than model-based RL, and
claims (i) data efficiency, (ii) reduced planning time and (iii) generalisation to novel tasks; its
Fig. 11 claims that the GP adaptation beats PhyPlan-NoAdapt. :func:`headline_claims` computes the
same comparisons from our rows, over the tasks every compared agent has results on: regret is the
mean over tasks of the regret after the budget, reasoning time the mean over tasks of the
cumulative reasoning time per context. The speed-up is computed both ways, each saying which it
is: reasoning only, and time to solution (reasoning plus each context's share of the per-task
training, :class:`.aggregate.CellResult`). Data efficiency counts real trials: the budget per
context, plus the real trials a learning agent's per-task training spent. The adaptation claim
tests PhyPlan against NoAdapt task by task (one-sided paired Wilcoxon, Holm over the tasks). The
generalisation claim is :mod:`.generalisation`'s.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from phyplan_agents.leaderboard.aggregate import SIGNIFICANCE, AgentRow, holm_adjusted, paired_wilcoxon

#: The paper's figures for each claim (Fig. 9 and its text).
PAPER_CLAIMS = {"regret_vs_best_control_only": ("DQN", 0.45), "regret_vs_mbpo": 0.70, "speedup_vs_mbpo": 3.0,
                "time_to_solution_vs_mbpo": 3.0, "success_vs_mbpo": 0.45}
#: The ablation the paper's Fig. 11 compares PhyPlan's GP adaptation against.
NO_ADAPTATION = "phyplan-noadapt"


@dataclasses.dataclass(frozen=True)
class Claim:
    """One comparison: what it says, our figure, the paper's, and the agents it compared."""

    name: str
    text: str  # e.g. "PhyPlan's regret is 41 % lower than dqn's (0.21 vs 0.36)"
    ours: float  # nan when it cannot be computed (then ``text`` says why)
    paper: float | None


def _find(rows: Sequence[AgentRow], paper_name: str, tasks: Sequence[str]) -> AgentRow | None:
    """The row standing for the paper's ``paper_name`` (registered under any name), if it has every task."""
    found = [row for row in rows if row.paper_name == paper_name and row.status == "ok" and row.complete(tasks)]
    return found[0] if found else None


def _lower(ours: float, theirs: float) -> float:
    return 1.0 - ours / theirs if theirs > 0 else math.nan


def _relative(reduction: float) -> str:
    """A regret reduction in words: "41 % lower" or, when ours is worse, "20 % higher"."""
    return f"{100 * abs(reduction):.0f} % {'lower' if reduction >= 0 else 'higher'}"


def _time_to_solution_claim(phyplan: AgentRow, mbpo: AgentRow, tasks: Sequence[str]) -> Claim:
    """The speed-up counting training: reasoning plus each context's share of the per-task training."""
    paper = PAPER_CLAIMS["time_to_solution_vs_mbpo"]
    cached = [row.name for row in (phyplan, mbpo) if any(row.cells[task].training_cached for task in tasks)]
    if cached:
        return Claim("time_to_solution_vs_mbpo", f"time to solution against {mbpo.name}: unknown, the models of "
                     f"{' and '.join(cached)} were loaded from the model cache, so the result files do not record "
                     "their training time (an empty cache, or PHYPLAN_MODEL_CACHE=off, measures it)", math.nan, paper)
    ours_training, theirs_training = phyplan.mean_training_share_s(tasks), mbpo.mean_training_share_s(tasks)
    ours_s = phyplan.mean_reasoning_s(tasks) + ours_training
    theirs_s = mbpo.mean_reasoning_s(tasks) + theirs_training
    speedup = theirs_s / ours_s if ours_s > 0 else math.nan
    return Claim("time_to_solution_vs_mbpo", f"counting training too, {phyplan.name} solves {speedup:.2g}x as fast "
                 f"as {mbpo.name} ({ours_s:.3g} s vs {theirs_s:.3g} s per context: reasoning plus the context's share "
                 f"of the per-task training, {ours_training:.3g} s vs {theirs_training:.3g} s; the paper: 3x faster)",
                 speedup, paper)


def _data_efficiency_claim(phyplan: AgentRow, learners: Sequence[AgentRow], tasks: Sequence[str]) -> Claim:
    """PhyPlan's regret and real trials beside those of the learning agent with the lowest regret."""
    budget = next(cell.budget for cell in phyplan.cells.values() if cell.budget)
    ours = phyplan.mean_regret(tasks)[0]
    if not learners:
        return Claim("data_efficiency", f"data efficiency: {phyplan.name} reaches regret {ours:.2f} with {budget} "
                     "real trials per context and none for training; no learning baseline has results to compare",
                     math.nan, None)
    best = min(learners, key=lambda row: row.mean_regret(tasks)[0])
    spent = [best.cells[task].training_real_trials for task in tasks]
    training = f"{sum(spent) / len(spent):.0f} per task" if all(math.isfinite(t) for t in spent) else \
        "an unrecorded number per task (models from the cache)"
    theirs = best.mean_regret(tasks)[0]
    return Claim("data_efficiency", f"data efficiency: {phyplan.name} reaches regret {ours:.2f} with {budget} real "
                 f"trials per context and none for training; the best learning baseline, {best.name}, {theirs:.2f} "
                 f"with {budget} per context plus {training} for its training (the paper: PhyPlan is data efficient)",
                 theirs - ours, None)


def adaptation_claim(rows: Sequence[AgentRow], tasks: Sequence[str]) -> Claim:
    """PhyPlan (the paper's GP adaptation) against :data:`NO_ADAPTATION`, task by task."""
    phyplan = _find(rows, "PhyPlan", tasks)
    no_adapt = next((row for row in rows if row.name == NO_ADAPTATION and row.status == "ok"
                     and row.complete(tasks)), None)
    if phyplan is None or no_adapt is None:
        return Claim("adaptation_vs_noadapt", "adaptation: needs results on every task for PhyPlan and "
                     f"{NO_ADAPTATION}", math.nan, None)
    lower = [task for task in tasks if phyplan.cells[task].regret_mean < no_adapt.cells[task].regret_mean]
    adjusted = holm_adjusted([paired_wilcoxon(phyplan.cells[task].regret_by_context,
                                              no_adapt.cells[task].regret_by_context)[0] for task in tasks])
    significant = [task for task, p in zip(tasks, adjusted) if p is not None and p < SIGNIFICANCE]
    ours, theirs = phyplan.mean_regret(tasks)[0], no_adapt.mean_regret(tasks)[0]
    return Claim("adaptation_vs_noadapt", f"adaptation: {phyplan.name}'s GP adaptation gives regret {ours:.3f} "
                 f"against {theirs:.3f} without it ({no_adapt.name}); lower on {len(lower)} of {len(tasks)} tasks, "
                 f"significantly on {len(significant)} ({', '.join(significant) or 'none'}; one-sided paired "
                 f"Wilcoxon, Holm over the tasks) (the paper, Fig. 11: adaptation converges where NoAdapt does not)",
                 theirs - ours, None)


def headline_claims(rows: Sequence[AgentRow], tasks: Sequence[str]) -> list[Claim]:
    """The paper's headline comparisons recomputed from ``rows`` (one split and setting)."""
    phyplan = _find(rows, "PhyPlan", tasks)
    mbpo = _find(rows, "MBPO", tasks)
    control_only = [row for row in rows if row.status == "ok" and row.tools == "reference" and row.complete(tasks)]
    best = min(control_only, key=lambda row: row.mean_regret(tasks)[0]) if control_only else None
    missing = "{}: needs results on every task for {}"
    paper_best, paper_reduction = PAPER_CLAIMS["regret_vs_best_control_only"]
    claims = []
    if phyplan is None or best is None:
        claims.append(Claim("regret_vs_best_control_only",
                            missing.format("regret against the best control-only baseline",
                                           "PhyPlan and a control-only baseline"), math.nan, paper_reduction))
    else:
        ours, theirs = phyplan.mean_regret(tasks)[0], best.mean_regret(tasks)[0]
        reduction = _lower(ours, theirs)
        claims.append(Claim("regret_vs_best_control_only",
                            f"{phyplan.name}'s regret is {_relative(reduction)} than that of the best "
                            f"control-only baseline, {best.name} ({ours:.2f} vs {theirs:.2f}; the paper: "
                            f"{100 * paper_reduction:.0f} % lower than {paper_best})", reduction, paper_reduction))
    if phyplan is None or mbpo is None:
        claims.append(Claim("regret_vs_mbpo", missing.format("regret against MBPO", "PhyPlan and MBPO"), math.nan,
                            PAPER_CLAIMS["regret_vs_mbpo"]))
        claims.append(Claim("speedup_vs_mbpo", missing.format("reasoning time against MBPO", "PhyPlan and MBPO"),
                            math.nan, PAPER_CLAIMS["speedup_vs_mbpo"]))
        claims.append(Claim("time_to_solution_vs_mbpo",
                            missing.format("time to solution against MBPO", "PhyPlan and MBPO"), math.nan,
                            PAPER_CLAIMS["time_to_solution_vs_mbpo"]))
    else:
        ours, theirs = phyplan.mean_regret(tasks)[0], mbpo.mean_regret(tasks)[0]
        reduction = _lower(ours, theirs)
        claims.append(Claim("regret_vs_mbpo", f"{phyplan.name}'s regret is {_relative(reduction)} than "
                            f"{mbpo.name}'s ({ours:.2f} vs {theirs:.2f}; the paper: 70 % lower)", reduction,
                            PAPER_CLAIMS["regret_vs_mbpo"]))
        ours_s, theirs_s = phyplan.mean_reasoning_s(tasks), mbpo.mean_reasoning_s(tasks)
        speedup = theirs_s / ours_s if ours_s > 0 else math.nan
        claims.append(Claim("speedup_vs_mbpo", f"{phyplan.name} reasons {speedup:.2g}x as fast as {mbpo.name} "
                            f"({ours_s:.3g} s vs {theirs_s:.3g} s of reasoning per context, training not counted; "
                            "the paper: 3x faster)", speedup, PAPER_CLAIMS["speedup_vs_mbpo"]))
        claims.append(_time_to_solution_claim(phyplan, mbpo, tasks))
        ours, theirs = phyplan.mean_success(tasks), mbpo.mean_success(tasks)
        higher = ours / theirs - 1 if theirs > 0 else math.nan
        relative = "undefined (MBPO never succeeds)" if math.isnan(higher) else f"{100 * higher:+.0f} %"
        claims.append(Claim("success_vs_mbpo", f"{phyplan.name}'s success rate is {100 * ours:.0f} % against "
                            f"{mbpo.name}'s {100 * theirs:.0f} % ({relative} relative; the paper: 45 % higher than "
                            "model-based RL)", higher, PAPER_CLAIMS["success_vs_mbpo"]))
    if phyplan is not None:
        learners = [row for row in rows if row.status == "ok" and row.complete(tasks) and row is not phyplan
                    and any(row.cells[task].fits_trained or row.cells[task].fits_from_cache for task in tasks)]
        claims.append(_data_efficiency_claim(phyplan, learners, tasks))
    claims.append(adaptation_claim(rows, tasks))
    for row in (phyplan, best, mbpo):
        if row is not None and not any(claim.name == f"success_{row.name}" for claim in claims):
            success = row.mean_success(tasks)
            claims.append(Claim(f"success_{row.name}", f"{row.name} reaches the goal in {100 * success:.0f} % of "
                                "contexts (mean over tasks)", success, None))
    return claims
