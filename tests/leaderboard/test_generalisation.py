"""The generalisation table: held-out tasks beside the tuned ones, tested against the best baseline with Holm."""
import math

import pytest

from phyplan_agents.leaderboard import aggregate, generalisation, report

TUNED = ["Launch", "Bounce"]
HELD_OUT = ["Cascade", "Causeway"]
CONTEXTS = 8


def cell(agent, task, regrets):
    result = aggregate.CellResult(agent, task, budget=5)
    result.regret_by_context = dict(enumerate(regrets))
    return result


def row(name, paper_name, tuned_regret, held_out_regrets):
    cells = {task: cell(name, task, [tuned_regret] * CONTEXTS) for task in TUNED}
    cells.update({task: cell(name, task, regrets) for task, regrets in zip(HELD_OUT, held_out_regrets)})
    return aggregate.AgentRow(name, paper_name, "ok", cells)


def rows():
    spread = [0.01 * i for i in range(CONTEXTS)]  # no ties between agents' pairs
    return [row("phyplan", "PhyPlan", 0.10, [[0.10 + s for s in spread], [0.30 + s for s in spread]]),
            row("mbpo", "MBPO", 0.30, [[0.50 + 2 * s for s in spread], [0.20 + 2 * s for s in spread]]),
            row("dqn", "DQN", 0.50, [[0.60 + s for s in spread], [0.40 + s for s in spread]])]


def test_each_agent_is_tested_against_the_best_baseline_of_each_held_out_task():
    table = generalisation.generalisation_table(rows(), TUNED, HELD_OUT, baselines={"mbpo", "dqn"})
    assert set(table) == {"phyplan", "mbpo", "dqn"}
    first, second = table["phyplan"]["Cascade"], table["phyplan"]["Causeway"]
    assert first.best_baseline == "mbpo" and second.best_baseline == "mbpo"  # the lowest baseline on each task
    assert first.regret == pytest.approx(0.135) and first.ratio == pytest.approx(1.35)
    assert first.p_adjusted is not None and first.p_adjusted < aggregate.SIGNIFICANCE  # lower in all 8 pairs
    assert second.p_adjusted > 0.5  # higher than mbpo's in most pairs: one-sided, not significant
    assert table["mbpo"]["Cascade"].p_adjusted is None  # the best baseline is not tested against itself
    # Holm over the family: the 4 tests of the table (phyplan and dqn on two tasks).
    raw = aggregate.paired_wilcoxon(rows()[0].cells["Cascade"].regret_by_context,
                                    rows()[1].cells["Cascade"].regret_by_context)[0]
    assert raw == pytest.approx(2.0 ** -CONTEXTS) and first.p_adjusted == pytest.approx(4 * raw)  # the smallest p


def test_no_baseline_with_results_leaves_the_task_untested():
    table = generalisation.generalisation_table(rows(), TUNED, HELD_OUT, baselines=set())
    assert all(cell.best_baseline is None and cell.p_adjusted is None
               for cells in table.values() for cell in cells.values())


def test_the_claims_state_the_papers_and_ours():
    lines = generalisation.generalisation_claims(rows(), TUNED, HELD_OUT, baselines={"mbpo", "dqn"})
    assert generalisation.PAPER_GENERALISATION_CLAIM in lines[0]
    assert "below every baseline's on 1 (Cascade)" in lines[1]
    assert "significantly below the best baseline's on 1 (Cascade" in lines[1]
    assert "within 1.5x of its mean on the tuned tasks (0.10) on 1 (Cascade)" in lines[1]  # Causeway: 3.35x


def test_the_leaderboard_shows_the_section_only_with_held_out_results():
    text = report.render_markdown(rows(), TUNED, "test", CONTEXTS, [0], "test", held_out=HELD_OUT,
                                  baselines={"mbpo", "dqn"})
    assert "## Generalisation: the held-out tasks" in text and "| phyplan | 0.10 ± 0.00 | 0.14 ± 0.01 (1.35x; **" in text
    assert "Cascade" not in text.split("## Generalisation")[0]  # the main tables are over the tuned tasks
    without = [aggregate.AgentRow(r.name, r.paper_name, "ok", {t: r.cells[t] for t in TUNED}) for r in rows()]
    for r in without:
        r.cells.update({t: aggregate.CellResult(r.name, t, status="no results yet") for t in HELD_OUT})
    assert "Generalisation" not in report.render_markdown(without, TUNED, "test", CONTEXTS, [0], "test",
                                                          held_out=HELD_OUT, baselines={"mbpo"})
    assert generalisation.generalisation_claims(without, TUNED, HELD_OUT, {"mbpo"})[-1].startswith("ours: no PhyPlan")
    assert math.isnan(without[0].mean_regret(HELD_OUT)[0])


def test_the_leaderboard_splits_the_held_out_tasks_and_tests_against_the_baselines_package():
    from phyplan_agents.eval.registry import registered_agents
    from phyplan_agents.leaderboard import cli
    import phyplan_envs

    held_out = list(phyplan_envs.HELD_OUT_TASKS)
    assert held_out  # the held-out tasks are registered (and run only when named)
    assert cli.split_held_out(["Launch", held_out[0], "Bounce"]) == (["Launch", "Bounce"], [held_out[0]])
    baselines = cli.baseline_names(registered_agents())
    assert {"random", "dqn", "ppo", "mbpo", "mcts-tool-control"} <= baselines
    assert not any(name.startswith("phyplan") for name in baselines)
