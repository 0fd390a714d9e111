"""The leaderboard's protocol: presets, one configuration and one context stream per table, failed
contexts counted, the paper's claims recomputed, the README's table from result files, and the Fig. 11
command."""
import argparse
import csv
import json
import math
from pathlib import Path

import pytest

from benchmarks import results_tables
from phyplan_agents import get_agent
from phyplan_agents.eval import configuration, results
from phyplan_agents.eval.cli import add_run_arguments
from phyplan_agents.eval.contexts import CONTEXT_SEED
from phyplan_agents.eval.registry import AgentSpec, registered_agents
from phyplan_agents.leaderboard import adaptation, aggregate, claims, cli, report
from phyplan_agents.leaderboard.presets import COMMITTED_ROOT, PRESETS
from tests.support.synthetic_results import context, write_unit

REPO = Path(__file__).resolve().parents[2]


def parse(*argv: str) -> argparse.Namespace:
    """The leaderboard's options as its ``main`` parses them (preset fields left unset)."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--preset", default="quick")
    add_run_arguments(parser, contexts=5)
    parser.set_defaults(**dict.fromkeys(cli.PRESET_OPTIONS), setting=None)
    return parser.parse_args(argv)


# --- presets -------------------------------------------------------------------------------------------
def test_the_paper_preset_is_the_papers_protocol():
    paper = PRESETS["paper"]
    assert paper.fit_budget == 1000 and paper.contexts >= 30 and set(paper.settings) == {"ideal", "realistic"}
    assert paper.results_root == str(COMMITTED_ROOT)
    assert not (REPO / ".gitignore").exists() or "leaderboard_results" not in (REPO / ".gitignore").read_text()
    assert paper.ablations
    assert paper.test_seed != CONTEXT_SEED  # a fresh test stream, not the default one every quick run has shown
    quick = PRESETS["quick"]
    assert quick.settings == ("realistic",) and quick.fit_budget is None and quick.results_root == "results"
    assert not quick.ablations


def test_the_quick_preset_leaves_out_the_ablation_rows_unless_named(monkeypatch, tmp_path):
    ran = []
    monkeypatch.setattr(cli, "run_units", lambda args, units, executor: ran.extend(units) or [])
    try:
        cli.main(["--tasks", "Launch", "--contexts", "1", "--results", str(tmp_path),
                  "--out", str(tmp_path / "out")])
    except SystemExit:
        pass  # nothing ran, so there is nothing to tabulate
    names = {unit.agent for unit in ran}
    ablations = {spec.name for spec in registered_agents() if spec.ablation}
    assert ablations and not names & ablations
    assert "phyplan-paper-mcts" in ablations and "phyplan" not in ablations


def test_options_override_a_preset_and_the_overrides_are_recorded():
    args = parse("--preset", "paper")
    preset, settings = cli.apply_preset(args)
    assert (args.contexts, args.seeds, args.fit_budget, args.results) == (30, (0,), 1000, "leaderboard_results")
    assert settings == ("ideal", "realistic") and preset.overridden == ()
    args = parse("--preset", "paper", "--contexts", "3", "--setting", "realistic", "--fit-budget", "50",
                 "--test-seed", "7")
    preset, settings = cli.apply_preset(args)
    assert (args.contexts, args.fit_budget, args.test_seed, settings) == (3, 50, 7, ("realistic",))
    assert preset.overridden == ("contexts", "fit_budget", "settings", "test_seed")
    assert preset.record()["settings"] == ["realistic"] and preset.record()["name"] == "paper"


def test_a_leaderboard_run_records_its_preset_and_every_agents_configuration(tmp_path):
    code = cli.main(["--agents", "random", "--tasks", "Launch", "--contexts", "2", "--trials", "1",
                     "--results", str(tmp_path), "--no-progress"])
    assert code == 0
    # The quick preset runs the realistic setting, whose results live in their own folder.
    data = json.loads((tmp_path / "realistic" / "test" / "random" / "Launch" / "seed0.json").read_text())
    assert data["preset"]["name"] == "quick" and data["preset"]["overridden"] == ["contexts", "results_root", "tasks"]
    assert data["header"]["setting"] == "realistic"
    recorded = data["configuration"]
    assert recorded["spec"]["name"] == "random" and recorded["spec"]["entry_point"] == get_agent("random").entry_point
    assert recorded["config"] is None  # the random agent has no config dataclass
    assert recorded["hash"] == configuration.configuration_hash(get_agent("random").entry_point, None, 0)
    summary = (tmp_path / "realistic" / "leaderboard" / "summary.md").read_text()
    assert summary.startswith("| agent | tools | Launch | mean |") and "| random |" in summary


# --- configuration hashes ----------------------------------------------------------------------------------
def test_the_leaderboard_refuses_one_agent_with_two_configuration_hashes(tmp_path, capsys):
    first = write_unit(tmp_path, "dqn", "Launch", [context(0, [0.5])], config_hash="1111")
    second = write_unit(tmp_path, "dqn", "Bounce", [context(0, [0.5])], config_hash="2222")
    spec = AgentSpec("dqn", "m:A", "a test agent")
    with pytest.raises(configuration.ConfigurationMismatch) as error:
        aggregate.collect(tmp_path, "test", [spec], ["Launch", "Bounce"], [0], 1, paper_only_rows=False)
    assert all(text in str(error.value) for text in ("1111", "2222", str(first), str(second)))
    code = cli.main(["--collect", "--agents", "dqn", "--tasks", "Launch", "Bounce", "--contexts", "1",
                     "--setting", "ideal", "--results", str(tmp_path)])
    assert code == 2 and "1111" in capsys.readouterr().err  # no table, and a one-line reason
    write_unit(tmp_path, "dqn", "Bounce", [context(0, [0.5])], config_hash="1111")
    rows = aggregate.collect(tmp_path, "test", [spec], ["Launch", "Bounce"], [0], 1, paper_only_rows=False)
    assert rows[0].cells["Bounce"].configuration_hashes == {"1111"}


# --- the test seed -------------------------------------------------------------------------------------------
def test_results_of_two_test_seeds_cannot_share_a_table(tmp_path):
    write_unit(tmp_path, "random", "Launch", [context(0, [0.5])], context_seed=CONTEXT_SEED)
    write_unit(tmp_path, "random-tools", "Launch", [context(0, [0.5])], context_seed=7)
    specs = [AgentSpec("random", "m:A", "a"), AgentSpec("random-tools", "m:B", "b")]
    with pytest.raises(ValueError, match="context seed 2026 .* and 7"):
        aggregate.collect(tmp_path, "test", specs, ["Launch"], [0], 1, paper_only_rows=False)


# --- honest aggregation ------------------------------------------------------------------------------------------
def test_failed_contexts_count_at_their_regret_so_far_and_are_listed(tmp_path):
    contexts = [context(0, [0.9]), context(1, [0.2, 0.6], status="failed"), context(2, [], status="failed")]
    write_unit(tmp_path, "dqn", "Launch", contexts)
    [row] = aggregate.collect(tmp_path, "test", [AgentSpec("dqn", "m:A", "a")], ["Launch"], [0], 3,
                              paper_only_rows=False)
    cell = row.cells["Launch"]
    assert cell.regret_by_context == pytest.approx({0: 0.1, 1: 0.4, 2: results.NO_TRIAL_REGRET})
    assert cell.regret_mean == pytest.approx((0.1 + 0.4 + 1.0) / 3) and cell.failed == 2
    assert cell.success_rate == pytest.approx(1 / 3)
    assert list(cell.regret_curve) == pytest.approx([(0.1 + 0.8 + 1.0) / 3] + [(0.1 + 0.4 + 1.0) / 3] * 4)
    text = report.render_markdown([row], ["Launch"], "test", 3, [0], "test")
    line = next(line for line in text.splitlines() if line.startswith("| dqn | reference |"))
    assert "(2/3 failed)" in line and "| 2 of 3 |" in line  # marked in the cell, counted in a column
    listed = text.split("## Failed contexts")[1]
    assert "context 1 (seed 0, regret 0.40)" in listed and "context 2 (seed 0, regret 1.00)" in listed


# --- the paper's claims -------------------------------------------------------------------------------------------
def claim_rows(tmp_path: Path) -> list[aggregate.AgentRow]:
    """PhyPlan (regret 0.2, 0.1 s per trial), DQN (0.4), PPO (0.5), MBPO (0.8, 0.3 s per trial) on one task."""
    for name, paper_name, reward, seconds, tools in [("phyplan", "PhyPlan", 0.8, 0.1, True),
                                                     ("dqn", "DQN", 0.6, 0.01, False), ("ppo", "PPO", 0.5, 0.01, False),
                                                     ("mbpo", "MBPO", 0.2, 0.3, False)]:
        write_unit(tmp_path, name, "Bounce", [context(i, [reward] * 5, seconds=seconds) for i in range(2)],
                   paper_name=paper_name, chooses_tools=tools)
    specs = [AgentSpec(name, f"m:{name}", name, paper_name=paper)
             for name, paper in [("phyplan", "PhyPlan"), ("dqn", "DQN"), ("ppo", "PPO"), ("mbpo", "MBPO")]]
    return aggregate.collect(tmp_path, "test", specs, ["Bounce"], [0], 2, paper_only_rows=False)


def test_the_headline_claims_are_computed_from_the_rows(tmp_path):
    found = {claim.name: claim for claim in claims.headline_claims(claim_rows(tmp_path), ["Bounce"])}
    assert found["regret_vs_best_control_only"].ours == pytest.approx(1 - 0.2 / 0.4)  # dqn is the best control-only
    assert "dqn" in found["regret_vs_best_control_only"].text and found["regret_vs_best_control_only"].paper == 0.45
    assert found["regret_vs_mbpo"].ours == pytest.approx(1 - 0.2 / 0.8)
    assert found["speedup_vs_mbpo"].ours == pytest.approx(3.0)  # 5 x 0.3 s against 5 x 0.1 s per context
    assert found["success_phyplan"].ours == 0 and "success_dqn" in found and "success_mbpo" in found


def test_success_data_efficiency_and_adaptation_claims(tmp_path):
    found = {claim.name: claim for claim in claims.headline_claims(claim_rows(tmp_path), ["Bounce"])}
    assert math.isnan(found["success_vs_mbpo"].ours) and "MBPO never succeeds" in found["success_vs_mbpo"].text
    assert "no learning baseline has results" in found["data_efficiency"].text  # these synthetic units train nothing
    assert "needs results on every task for PhyPlan and phyplan-noadapt" in found["adaptation_vs_noadapt"].text
    write_unit(tmp_path, "phyplan-noadapt", "Bounce", [context(i, [0.7] * 5) for i in range(2)], chooses_tools=True)
    rows = claim_rows(tmp_path) + aggregate.collect(tmp_path, "test", [AgentSpec("phyplan-noadapt", "m:N", "n")],
                                                    ["Bounce"], [0], 2, paper_only_rows=False)
    adaptation = next(c for c in claims.headline_claims(rows, ["Bounce"]) if c.name == "adaptation_vs_noadapt")
    assert adaptation.ours == pytest.approx(0.3 - 0.2)
    assert "regret 0.200 against 0.300 without it (phyplan-noadapt); lower on 1 of 1 tasks, significantly on 0" \
        in adaptation.text  # 2 pairs cannot reach p < 0.05


def test_missing_agents_make_a_claim_say_what_it_needs(tmp_path):
    rows = [row for row in claim_rows(tmp_path) if row.name != "mbpo"]
    found = {claim.name: claim for claim in claims.headline_claims(rows, ["Bounce"])}
    assert math.isnan(found["regret_vs_mbpo"].ours) and "needs results" in found["regret_vs_mbpo"].text
    text = report.render_markdown(rows, ["Bounce"], "test", 2, [0], "test")
    assert "## The paper's headline claims, recomputed" in text and "50 % lower than that of the best" in text


# --- committed results and the README --------------------------------------------------------------------------
def test_the_readme_block_is_what_the_result_files_give(tmp_path, capsys):
    rows = claim_rows(tmp_path)
    summary = cli.summary_markdown({"ideal": rows, "realistic": rows}, ["Bounce"])
    readme = f"# title\n\ntext\n{cli.README_BEGIN}\nstale table\n{cli.README_END}\nmore\n"
    updated = cli.replace_readme_block(readme, summary)
    assert cli.readme_block(updated) == summary and updated.endswith(f"{cli.README_END}\nmore\n")
    assert "| setting |" in summary.splitlines()[0] and "Headline claims, realistic setting:" in summary
    # The CLI writes the same from the files alone.
    readme_path = tmp_path / "README.md"
    readme_path.write_text(readme)
    names = ["phyplan", "dqn", "ppo", "mbpo"]
    code = cli.main(["--collect", "--agents", *names, "--tasks", "Bounce", "--contexts", "2", "--setting",
                     "ideal", "--results", str(tmp_path), "--out", str(tmp_path / "out"),
                     "--readme", str(readme_path)])
    assert code == 0
    printed = capsys.readouterr().out  # the claims are printed too
    assert "headline claims, ideal setting:\n- phyplan's regret is 50 % lower than that of the best" in printed
    expected = cli.summary_markdown(
        {"ideal": aggregate.collect(tmp_path, "test", [get_agent(name) for name in names], ["Bounce"], [0], 2,
                                    paper_only_rows=False)}, ["Bounce"])
    assert cli.readme_block(readme_path.read_text()) == expected
    assert (tmp_path / "out" / "summary.md").read_text() == expected
    with pytest.raises(ValueError, match="must hold the lines"):
        cli.replace_readme_block("no markers", summary)


def test_the_readme_table_equals_the_committed_results():
    readme = (REPO / "README.md").read_text()
    committed = REPO / COMMITTED_ROOT
    if cli.README_BEGIN not in readme or not any(committed.glob("**/seed*.json")):
        pytest.skip("no committed results yet (leaderboard_results/): nothing to compare the README with")
    agents = registered_agents()
    rows, tasks = results_tables.collect_rows(agents, committed)  # the held-out tasks too: their sections
    assert cli.readme_block(readme) == cli.summary_markdown(rows, tasks, cli.baseline_names(agents))


# --- Fig. 11 -------------------------------------------------------------------------------------------------------
def test_the_adaptation_command_runs_any_agents_on_one_context(tmp_path):
    code = adaptation.main(["--agents", "random", "random-tools", "--task", "Launch", "--trials", "3",
                            "--setting", "ideal", "--results", str(tmp_path)])
    assert code == 0
    with open(tmp_path / "adaptation.csv") as file:
        rows = list(csv.DictReader(file))
    assert [(row["agent"], row["trial"]) for row in rows] == [(a, str(t)) for a in ("random", "random-tools")
                                                              for t in (1, 2, 3)]
    assert (tmp_path / "adaptation.png").read_bytes()[:4] == b"\x89PNG"
    unit = adaptation.units(["random"], "Launch", ["ideal"], 3, 0, "test", str(tmp_path))[0]
    assert json.loads(unit.path.read_text())["header"]["trials"] == 3


def test_the_plots_take_failed_contexts_and_an_agent_that_failed_everywhere(tmp_path):
    write_unit(tmp_path, "dqn", "Launch", [context(0, [0.5, 0.7]), context(1, [0.2], status="failed")])
    write_unit(tmp_path, "mbpo", "Launch", [context(0, [], status="failed")])  # nothing completed: nothing to time
    specs = [AgentSpec("dqn", "m:A", "a"), AgentSpec("mbpo", "m:B", "b")]
    rows = aggregate.collect(tmp_path, "test", specs, ["Launch"], [0], 2, paper_only_rows=False)
    paths = cli.write_leaderboard(tmp_path / "out", rows, ["Launch"], "test", 2, [0], "test")
    assert [path.name for path in paths][2:] == ["regret_vs_trial.png", "regret_vs_time.png",
                                                 "regret_vs_time_with_training.png"]
    assert all(path.stat().st_size > 10_000 for path in paths[2:])
    assert "| mbpo | reference | 1.00 ± – (1/1 failed)" in paths[0].read_text()


def test_a_claim_that_does_not_hold_says_higher(tmp_path):
    write_unit(tmp_path, "phyplan", "Bounce", [context(0, [0.4])], paper_name="PhyPlan", chooses_tools=True)
    write_unit(tmp_path, "dqn", "Bounce", [context(0, [0.5])], paper_name="DQN")
    specs = [AgentSpec("phyplan", "m:P", "p", paper_name="PhyPlan"), AgentSpec("dqn", "m:D", "d", paper_name="DQN")]
    rows = aggregate.collect(tmp_path, "test", specs, ["Bounce"], [0], 1, paper_only_rows=False)
    [claim] = [c for c in claims.headline_claims(rows, ["Bounce"]) if c.name == "regret_vs_best_control_only"]
    assert claim.ours == pytest.approx(1 - 0.6 / 0.5) and "20 % higher than that of the best" in claim.text
