"""The paper's headline claims, computed from our leaderboard rows (one setting at a time).

The paper (section 7, Fig. 9) says PhyPlan's regret is 45 % lower than that of the best
control-only baseline (DQN), that against MBPO it is 3x faster with 70 % lower regret, and
reports success rates. :func:`headline_claims` computes the same comparisons from our rows, over
the tasks every compared agent has results on: regret is the mean over tasks of the regret after
the budget, reasoning time the mean over tasks of the cumulative reasoning time per context. The
speed-up is computed both ways, each saying which it is: reasoning only, and time to solution
(reasoning plus each context's share of the per-task training, :class:`.aggregate.CellResult`).
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from phyplan_agents.leaderboard.aggregate import AgentRow

#: The paper's figures for each claim (Fig. 9 and its text).
PAPER_CLAIMS = {"regret_vs_best_control_only": ("DQN", 0.45), "regret_vs_mbpo": 0.70, "speedup_vs_mbpo": 3.0,
                "time_to_solution_vs_mbpo": 3.0}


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
    for row in (phyplan, best, mbpo):
        if row is not None and not any(claim.name == f"success_{row.name}" for claim in claims):
            success = row.mean_success(tasks)
            claims.append(Claim(f"success_{row.name}", f"{row.name} reaches the goal in {100 * success:.0f} % of "
                                "contexts (mean over tasks)", success, None))
    return claims
