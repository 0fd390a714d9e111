"""The leaderboard: tables, CSV, plots and significance tests from a tiny run; rows for agents not run."""
import csv
import json
import math

import pytest

from phyplan_agents import UnitSpec, get_agent, run_sweep
from phyplan_agents.eval.registry import AgentSpec
from phyplan_agents.leaderboard import aggregate, cli, report
from tests.support.synthetic_results import context, write_unit

CONTEXTS = 3
NO_ENDPOINT = AgentSpec("llm", "baselines.llm.agent:LLMAgent", "an LLM", paper_name="LLM",
                        availability=lambda: (False, "no LLM endpoint configured"))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("results")
    agents = [get_agent("random"), get_agent("random-tools")]
    run_sweep([UnitSpec(agent=spec.name, entry_point=spec.entry_point, task="Launch", contexts=CONTEXTS,
                        results_root=str(root)) for spec in agents], progress=False)
    rows = aggregate.collect(root, "test", [*agents, NO_ENDPOINT], ["Launch"], seeds=[0], contexts=CONTEXTS)
    out = root / "leaderboard"
    paths = cli.write_leaderboard(out, rows, ["Launch"], "test", CONTEXTS, [0], "phyplan-leaderboard (test)")
    return root, rows, {path.name: path for path in paths}


def test_markdown_has_the_table_1_layout_with_paper_figures(tiny_run):
    _, rows, files = tiny_run
    text = files["leaderboard.md"].read_text()
    random_cell = rows[0].cells["Launch"]
    assert random_cell.runs == CONTEXTS and random_cell.failed == 0 and len(random_cell.regret_by_context) == CONTEXTS
    line = next(line for line in text.splitlines() if line.startswith("| random |"))
    assert f"{random_cell.regret_mean:.2f} ± {random_cell.regret_se:.2f} [0.40]" in line  # paper: Random, Launch
    assert "| reference |" in line
    assert next(line for line in text.splitlines() if line.startswith("| random-tools |")).split(" | ")[1] == "chooses"
    for heading in ("Regret after 5 trials", "Success rate", "Reasoning time", "Regret after each trial", "Wilcoxon"):
        assert heading in text
    # The per-trial table ends with the regret after the last trial, which is the headline figure.
    curve = next(line for line in text.splitlines() if line.startswith("| random | Launch |")).strip(" |").split(" | ")
    assert len(curve) == 2 + 5 and float(curve[-1]) == pytest.approx(random_cell.regret_mean, abs=5e-4)
    assert [float(v) for v in curve[2:]] == sorted((float(v) for v in curve[2:]), reverse=True)  # best so far


def test_unavailable_and_paper_only_agents_get_a_row_saying_why(tiny_run):
    text = tiny_run[2]["leaderboard.md"].read_text()
    llm = next(line for line in text.splitlines() if line.startswith("| llm |"))
    assert "not run: no LLM endpoint configured" in llm and "[0.40]" in llm
    phyplan = next(line for line in text.splitlines() if line.startswith("| PhyPlan |"))
    assert "not run: no agent in this repository implements it yet" in phyplan and "[0.05]" in phyplan
    assert not any(line.startswith("| Random |") for line in text.splitlines())  # "random" stands for it


def test_csv_has_one_row_per_agent_and_task(tiny_run):
    with open(tiny_run[2]["leaderboard.csv"]) as file:
        table = {row["agent"]: row for row in csv.DictReader(file)}
    assert {"random", "random-tools", "llm", "PhyPlan", "DQN"} <= set(table)
    assert table["random"]["status"] == "ok" and int(table["random"]["runs"]) == CONTEXTS
    assert float(table["random"]["regret_mean"]) == pytest.approx(tiny_run[1][0].cells["Launch"].regret_mean)
    assert float(table["random"]["paper_regret"]) == 0.40
    assert table["llm"]["status"] == "not run: no LLM endpoint configured"


def test_plots_are_written(tiny_run):
    for name in ("regret_vs_trial.png", "regret_vs_time.png", "regret_vs_time_with_training.png"):
        assert tiny_run[2][name].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert tiny_run[2][name].stat().st_size > 10_000


def test_paired_wilcoxon_is_one_sided_and_paired_over_shared_contexts():
    better = {0: 0.1, 1: 0.2, 2: 0.3, 3: 0.1, 4: 0.2, 5: 0.9}
    worse = {0: 0.5, 1: 0.6, 2: 0.7, 3: 0.8, 4: 0.9}  # context 5 missing: left out of the pairs
    p, pairs = aggregate.paired_wilcoxon(better, worse)
    assert pairs == 5 and p == pytest.approx(1 / 32)  # all five pairs favour "better": the exact minimum
    assert aggregate.paired_wilcoxon(worse, better)[0] == pytest.approx(1.0)
    assert aggregate.paired_wilcoxon(worse, worse) == (None, 5)  # all ties: no evidence either way


def test_holm_adjusts_a_family_of_p_values_step_down():
    adjusted = aggregate.holm_adjusted([0.01, None, 0.04, 0.03, 0.5])
    # m = 4 tested: 4 x 0.01, then max(0.04, 3 x 0.03), max(0.09, 2 x 0.04), then 1 x 0.5.
    assert adjusted[1] is None and adjusted[0] == pytest.approx(0.04) and adjusted[4] == pytest.approx(0.5)
    assert adjusted[3] == pytest.approx(0.09) and adjusted[2] == pytest.approx(0.09)
    assert aggregate.holm_adjusted([0.5, 0.6]) == [1.0, 1.0]  # capped at 1
    assert aggregate.holm_adjusted([]) == [] and aggregate.holm_adjusted([None]) == [None]


def test_the_significance_tables_state_their_correction_and_family(tiny_run):
    text = tiny_run[2]["leaderboard.md"].read_text()
    section = text[text.index("## Paired one-sided Wilcoxon"):]
    assert "Holm-adjusted" in section and "each ordered pair of agents, 2 x 1 = 2 here" in section


def test_collect_only_cli_reads_what_exists(tiny_run, tmp_path):
    root = tiny_run[0]
    code = cli.main(["--collect", "--agents", "random", "--tasks", "Launch", "--contexts", str(CONTEXTS),
                     "--setting", "ideal", "--results", str(root), "--out", str(tmp_path)])
    assert code == 0
    text = (tmp_path / "leaderboard.md").read_text()
    assert "| random |" in text and "| PhyPlan |" not in text  # --agents given: no paper-only rows


def test_leaderboard_cli_rejects_unknown_names():
    with pytest.raises(SystemExit):
        cli.main(["--agents", "nope", "--collect"])


def test_fits_that_loaded_a_cached_model_are_counted_apart_not_averaged_in(tiny_run):
    root = tiny_run[0]
    unit = json.loads(next(root.glob("test/random/Launch/seed*.json")).read_text())
    fit = {"budget": 200, "proxy_calls": 0, "error": None}
    unit = {**unit, "capabilities": {**unit["capabilities"], "trains": True}}
    trained = {**unit, "fits": [{**fit, "wall_s": 12.0, "real_trials": 200}]}
    loaded = {**unit, "header": {**unit["header"], "seed": 1}, "fits": [{**fit, "wall_s": 0.02, "real_trials": 0}]}
    cell = aggregate.summarize_units("dqn", "Launch", [trained, loaded], CONTEXTS)
    assert (cell.fit_wall_s, cell.fit_real_trials, cell.fits_trained, cell.fits_from_cache) == (12.0, 200, 1, 1)
    only_loaded = aggregate.summarize_units("dqn", "Launch", [loaded], CONTEXTS)
    assert math.isnan(only_loaded.fit_wall_s) and only_loaded.fits_from_cache == 1
    row = aggregate.AgentRow("dqn", None, "ok", {"Launch": only_loaded})
    text = report.render_markdown([row], ["Launch"], "test", CONTEXTS, [0], "test")
    assert next(line for line in text.splitlines() if line.startswith("| dqn |") and "of 1" in line).endswith(
        "| cached | cached | 1 of 1 |")  # unknown, never 0 s


def test_the_leaderboard_counts_fallbacks_and_names_the_software(tmp_path):
    reported = {**context(0, [0.5, 0.6]), "diagnostics": {"fallbacks": 2, "transcript": None}}
    data = json.loads(write_unit(tmp_path, "llm", "Launch", [reported]).read_text())
    cell = aggregate.summarize_units("llm", "Launch", [data], contexts=1)
    assert cell.fallbacks == 2
    text = report.render_markdown([aggregate.AgentRow("llm", None, "ok", {"Launch": cell})], ["Launch"], "test", 1,
                                  [0], "test")
    header = next(line for line in text.splitlines() if line.startswith("| agent | tools |"))
    row = next(line for line in text.splitlines() if line.startswith("| llm |"))
    assert "fallbacks" in header.split("|")[-3] and row.split("|")[-3].strip() == "2"
    assert f"Results from phyplan {data['run']['software']['phyplan']}" in text


def test_a_fit_counts_as_recorded_only_with_its_model_trained_on_the_whole_budget():
    fit = {"error": None, "budget": 200, "real_trials": 0, "wall_s": 0.1}
    assert not aggregate.fit_is_recorded(fit)  # an older file: where the model came from is unknown
    assert aggregate.fit_is_recorded({**fit, "model": {"cached": True, "real_trials": 200, "code": "abc"}})
    assert not aggregate.fit_is_recorded({**fit, "model": {"cached": True, "real_trials": 20, "code": "abc"}})
    assert not aggregate.fit_is_recorded({**fit, "error": "boom", "model": {"cached": False, "real_trials": 200}})
