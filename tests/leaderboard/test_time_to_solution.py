"""Time to solution as the paper counts it (reasoning plus each context's share of the per-task
training, a cached model's unknown), the speed-up claim both ways, and the compute time of results."""
import csv
import json
import math

import pytest

from phyplan_agents.leaderboard import aggregate, claims, cli, report
from tests.support.synthetic_results import context, write_unit

FIT = {"budget": 10, "proxy_calls": 0, "error": None}


def trained_fit(wall_s: float) -> dict:
    return {**FIT, "wall_s": wall_s, "real_trials": 10, "cpu_s": wall_s}


def cached_fit() -> dict:
    return {**FIT, "wall_s": 0.02, "real_trials": 0, "cpu_s": 0.02}


def unit_data(tmp_path, agent: str, fits: list[dict] | None, seconds: float = 0.01, contexts: int = 2,
              paper_name: str | None = None, **recorded) -> dict:
    """A synthetic result file of ``contexts`` contexts (each trial's act taking ``seconds``); ``fits``
    None: an agent that does not train. ``recorded``: keys every context gets (e.g. CPU seconds)."""
    played = [{**context(index, [0.5, 0.6, 0.7, 0.8, 0.9], seconds=seconds), **recorded} for index in range(contexts)]
    path = write_unit(tmp_path, agent, "Launch", played, paper_name=paper_name)
    data = json.loads(path.read_text())
    if fits is not None:
        data.update(fits=fits, capabilities={**data["capabilities"], "trains": True})
    path.write_text(json.dumps(data))
    return data


def test_each_context_bears_its_share_of_the_training_of_its_unit(tmp_path):
    data = unit_data(tmp_path, "dqn", [trained_fit(40.0)], seconds=0.1, contexts=4)
    cell = aggregate.summarize_units("dqn", "Launch", [data], contexts=2)  # the table uses 2 of the 4
    assert cell.training_share_s == pytest.approx(10.0)  # the fit served all 4 contexts of its unit
    assert cell.median_context_reasoning_s == pytest.approx(5 * 0.1)  # five acts, no reset or observe time
    assert cell.time_to_solution_s == pytest.approx(10.5) and cell.training_real_trials == 10
    assert not cell.training_cached


def test_a_unit_that_reloaded_the_model_it_trained_counts_that_training(tmp_path):
    resumed = unit_data(tmp_path, "dqn", [trained_fit(30.0), cached_fit()])  # the restarted agent read the cache
    assert aggregate.unit_training(resumed).share_s == pytest.approx(15.0)
    refitted = unit_data(tmp_path, "dqn", [trained_fit(30.0), trained_fit(10.0)])  # no cache: it trained twice
    assert aggregate.unit_training(refitted) == aggregate.UnitTraining(40.0, 20, 2)


def test_a_cached_model_has_an_unknown_training_share_never_0_s(tmp_path):
    cached = aggregate.summarize_units("ppo", "Launch", [unit_data(tmp_path, "ppo", [cached_fit()])], contexts=2)
    assert cached.training_cached and math.isnan(cached.training_share_s) and math.isnan(cached.time_to_solution_s)
    untrained = aggregate.summarize_units("random", "Launch", [unit_data(tmp_path, "random", None)], contexts=2)
    assert untrained.training_share_s == 0 and untrained.training_real_trials == 0 and not untrained.training_cached
    rows = [aggregate.AgentRow(name, None, "ok", {"Launch": cell}) for name, cell in
            (("ppo", cached), ("random", untrained))]
    text = report.render_markdown(rows, ["Launch"], "test", 2, [0], "test")
    section = text.split("## Time to solution per context")[1].split("##")[0]
    assert "| ppo | ? (0.05 s + cached) | cached |" in section
    assert "| random | 0.05 s (0.05 s + 0 s) | 0 |" in section
    report.write_csv(tmp_path / "table.csv", rows, ["Launch"], "test")
    with open(tmp_path / "table.csv") as file:
        table = {row["agent"]: row for row in csv.DictReader(file)}
    assert (table["ppo"]["training"], table["ppo"]["training_share_s"]) == ("cached", "nan")
    assert (table["random"]["training"], float(table["random"]["time_to_solution_s"])) == ("none", pytest.approx(0.05))


def test_the_speedup_claim_is_computed_with_and_without_training(tmp_path):
    phyplan = unit_data(tmp_path, "phyplan", None, seconds=0.4, paper_name="PhyPlan")  # 2 s per context
    mbpo = unit_data(tmp_path, "mbpo", [trained_fit(8.0)], seconds=0.2, paper_name="MBPO")  # 1 s + 8 s / 2
    rows = [aggregate.AgentRow(name, paper, "ok", {"Launch": aggregate.summarize_units(name, "Launch", [data], 2)})
            for name, paper, data in (("phyplan", "PhyPlan", phyplan), ("mbpo", "MBPO", mbpo))]
    found = {claim.name: claim for claim in claims.headline_claims(rows, ["Launch"])}
    reasoning, solution = found["speedup_vs_mbpo"], found["time_to_solution_vs_mbpo"]
    assert reasoning.ours == pytest.approx(0.5) and "training not counted" in reasoning.text
    assert solution.ours == pytest.approx(2.5) and solution.paper == 3.0
    assert solution.text == ("counting training too, phyplan solves 2.5x as fast as mbpo (2 s vs 5 s per context: "
                             "reasoning plus the context's share of the per-task training, 0 s vs 4 s; the paper: "
                             "3x faster)")
    cached = unit_data(tmp_path, "mbpo", [cached_fit()], seconds=0.2, paper_name="MBPO")
    rows[1].cells["Launch"] = aggregate.summarize_units("mbpo", "Launch", [cached], 2)
    unknown = next(c for c in claims.headline_claims(rows, ["Launch"]) if c.name == "time_to_solution_vs_mbpo")
    assert math.isnan(unknown.ours) and "unknown, the models of mbpo were loaded from the model cache" in unknown.text


def test_compute_time_is_cpu_where_recorded_else_wall_saying_which(tmp_path):
    timed = unit_data(tmp_path / "new", "dqn", [trained_fit(40.0)], agent_cpu_s=1.5, harness_cpu_s=0.5)
    older = unit_data(tmp_path / "old", "dqn", [trained_fit(40.0)])  # written before CPU time was recorded
    older["run"].update(started="2026-01-01T10:00:00+00:00", finished="2026-01-01T10:05:00+00:00")
    untimed = unit_data(tmp_path / "bare", "random", None)
    assert aggregate.summarize_units("dqn", "Launch", [timed], 2).compute == aggregate.ComputeTime(cpu_s=44.0,
                                                                                                 cpu_units=1)
    rows = {"ideal": [aggregate.AgentRow("dqn", None, "ok", {"Launch": aggregate.summarize_units(
                "dqn", "Launch", [timed, {**older, "header": {**older["header"], "seed": 1}}], 2)}),
                      aggregate.AgentRow("random", None, "ok",
                                         {"Launch": aggregate.summarize_units("random", "Launch", [untimed], 2)})]}
    assert report.compute_time_lines(rows, ["Launch"]) == [
        "Compute time of the tabulated results (ideal setting; CPU where a result file records it, else its run's "
        "wall time):",
        "  dqn: 44 s CPU (1 unit) + 5 min wall (1 unit without CPU time)",
        "  random: 1 unit without any time",
        "  total: 44 s CPU (1 unit) + 5 min wall (1 unit without CPU time) + 1 unit without any time"]


def test_collect_prints_the_compute_time_of_what_it_tabulated(tmp_path, capsys):
    unit_data(tmp_path, "random", None, agent_cpu_s=1.0, harness_cpu_s=2.0)
    code = cli.main(["--collect", "--agents", "random", "--tasks", "Launch", "--contexts", "2", "--setting", "ideal",
                     "--results", str(tmp_path), "--out", str(tmp_path / "out")])
    assert code == 0
    lines = capsys.readouterr().out.splitlines()
    start = lines.index("Compute time of the tabulated results (ideal setting; CPU where a result file records it, "
                        "else its run's wall time):")
    assert lines[start + 1:start + 3] == ["  random: 6 s CPU (1 unit)", "  total: 6 s CPU (1 unit)"]
