"""What the CLIs say (issue 19): the MuJoCo warning, progress in a log, skipped agents, one line instead
of a traceback for bad files and missing packages, Ctrl-C and resuming, and help that names the defaults."""
import os

import pytest

from phyplan_agents import UnitSpec, run_unit
from phyplan_agents.eval import evaluate, executors, harness, leaderboard, provenance, report, results
from phyplan_agents.eval.aggregate import collect
from phyplan_agents.eval.presets import PRESETS
from phyplan_agents.eval.registry import AgentSpec
from phyplan_envs._version import MUJOCO_VERSION
from tests.support.synthetic_results import context, write_unit

RANDOM = "baselines.random_agent:RandomAgent"
TINY = ["--agent", "random", "--task", "Launch", "--contexts", "1", "--trials", "1", "--setting", "ideal"]


def random_unit(root, **options) -> UnitSpec:
    return UnitSpec(**{"agent": "random", "entry_point": RANDOM, "task": "Launch", "contexts": 1, "trials": 1,
                       "results_root": str(root), **options})


def with_mujoco(path, version: str) -> None:
    """Make the result file at ``path`` say it was recorded with MuJoCo ``version``."""
    data = results.read_json(path)
    data["run"]["software"]["mujoco"] = version
    results.write_json_atomic(path, data)


@pytest.fixture
def mujoco_installed(monkeypatch):
    """Pretend that another MuJoCo is installed."""
    real = provenance._installed_version
    monkeypatch.setattr(provenance, "_installed_version",
                        lambda distribution: "4.2.0" if distribution == "mujoco" else real(distribution))
    return "4.2.0"


# --- A: the MuJoCo warning -----------------------------------------------------------------------------------
def test_the_header_warns_when_the_installed_mujoco_is_not_the_results_one(tmp_path, mujoco_installed, capsys):
    with_mujoco(write_unit(tmp_path, "random", "Launch", [context(0, [0.5])]), MUJOCO_VERSION)
    code = leaderboard.main(["--collect", "--agents", "random", "--tasks", "Launch", "--contexts", "1", "--setting",
                             "ideal", "--results", str(tmp_path)])
    assert code == 0
    assert (f"warning: MuJoCo 4.2.0 is installed; the results in {tmp_path} were recorded with {MUJOCO_VERSION}, so "
            "rerun trials may land millimetres to centimetres apart and table cells move within their errors "
            "(docs/tasks.md, 'MuJoCo versions')") in capsys.readouterr().err


def test_a_fresh_run_is_compared_with_the_pinned_mujoco(tmp_path, mujoco_installed, monkeypatch, capsys):
    monkeypatch.setattr(leaderboard, "run_units", lambda args, units, executor: None)  # nothing needs to run
    leaderboard.main(["--agents", "random", "--tasks", "Launch", "--contexts", "1", "--results", str(tmp_path)])
    assert (f"warning: MuJoCo 4.2.0 is installed; this package pins {MUJOCO_VERSION}, with which its committed "
            "results were recorded, so rerun trials may land") in capsys.readouterr().err
    monkeypatch.setattr(provenance, "_installed_version", lambda distribution: MUJOCO_VERSION)
    assert provenance.mujoco_warning(set(), "results") is None
    assert provenance.mujoco_warning({MUJOCO_VERSION}, "results") is None


def test_the_table_notes_results_recorded_with_another_mujoco(tmp_path):
    with_mujoco(write_unit(tmp_path, "random", "Launch", [context(0, [0.5])]), "4.2.0")
    rows = collect(tmp_path, "test", [AgentSpec("random", RANDOM, "r")], ["Launch"], [0], 1, paper_only_rows=False)
    text = report.render_markdown(rows, ["Launch"], "test", 1, [0], "test")
    assert f"Recorded with MuJoCo 4.2.0, not the {MUJOCO_VERSION} this package pins" in text


# --- B: progress without a terminal, skipped agents ---------------------------------------------------------
def test_a_log_gets_one_line_per_finished_unit(tmp_path, capsys):
    assert evaluate.main([*TINY, "--tasks", "Launch", "Bounce", "--results", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()  # captured: not a terminal
    assert lines[0].startswith("[1/2 units, about ")
    assert " left] random/Launch/seed0 (ideal setting): regret " in lines[0]
    assert lines[1].startswith("[2/2 units, all done] random/Bounce/seed0 (ideal setting): regret ")
    assert lines[1].endswith(" s") and "after 1 trials, 0/1 contexts failed" in lines[1]
    # A rerun keeps the finished units and says so.
    assert evaluate.main([*TINY, "--tasks", "Launch", "Bounce", "--results", str(tmp_path)]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "2 of 2 units are finished already and kept (--force redoes them)"


def test_the_leaderboard_names_every_agent_it_skips(tmp_path, monkeypatch, capsys):
    unavailable = AgentSpec("offline", RANDOM, "needs a server", availability=lambda: (False, "no server here"))
    registered = leaderboard.get_agent
    monkeypatch.setattr(leaderboard, "get_agent", lambda name: unavailable if name == "offline" else registered(name))
    monkeypatch.setattr(leaderboard, "run_units", lambda args, units, executor: None)
    leaderboard.main(["--agents", "random", "offline", "--tasks", "Launch", "--results", str(tmp_path)])
    out = capsys.readouterr().out
    assert "skipping offline: no server here" in out.splitlines() and "skipping random" not in out


# --- C: one line instead of a traceback ---------------------------------------------------------------------
def truncate(path) -> None:
    path.write_text(path.read_text()[:40])


def test_a_truncated_result_file_is_named_in_one_line(tmp_path, capsys):
    unit = random_unit(tmp_path)
    run_unit(unit)
    truncate(unit.path)
    assert evaluate.main([*TINY, "--results", str(tmp_path)]) == 1
    captured = capsys.readouterr()
    assert f"{unit.path} is not valid JSON" in captured.err and "delete it or use --force" in captured.err
    assert "Traceback" not in captured.err and "regret after" not in captured.out
    code = leaderboard.main(["--collect", "--agents", "random", "--tasks", "Launch", "--contexts", "1", "--setting",
                             "ideal", "--results", str(tmp_path)])
    assert code == 2 and f"{unit.path} is not valid JSON" in capsys.readouterr().err
    assert evaluate.main([*TINY, "--results", str(tmp_path), "--force"]) == 0


def test_a_truncated_context_file_is_named_in_one_line(tmp_path, capsys):
    unit = random_unit(tmp_path)
    results.write_json_atomic(results.partial_dir(unit.path) / "header.json", unit.header())
    broken = results.context_file(unit.path, 0)
    broken.write_text('{"index": 0, "goal": [0.1')
    assert evaluate.main([*TINY, "--results", str(tmp_path)]) == 1
    error = capsys.readouterr().err
    assert f"CorruptResultFile: {broken} is not valid JSON" in error and "delete it or use --force" in error


@pytest.mark.parametrize("blocker", ["read-only folder", "file in the way"])
def test_collect_into_a_folder_it_cannot_write_is_one_line(tmp_path, blocker, capsys):
    write_unit(tmp_path, "random", "Launch", [context(0, [0.5])])
    if blocker == "read-only folder":
        if os.geteuid() == 0:
            pytest.skip("root writes into read-only folders")
        tmp_path.chmod(0o555)
    else:
        (tmp_path / "leaderboard").write_text("not a folder")
    try:
        code = leaderboard.main(["--collect", "--agents", "random", "--tasks", "Launch", "--contexts", "1",
                                 "--setting", "ideal", "--results", str(tmp_path)])
    finally:
        tmp_path.chmod(0o755)
    error = capsys.readouterr().err
    assert code == 2 and f"cannot write {tmp_path / 'leaderboard'}" in error and "give --out a writable folder" in error


def test_the_ray_executor_without_ray_is_a_usage_error(monkeypatch, capsys):
    monkeypatch.setattr(executors, "is_installed", lambda module: module != "ray")
    with pytest.raises(SystemExit) as exit_info:
        evaluate.main([*TINY, "--executor", "ray"])
    assert exit_info.value.code == 2
    assert "--executor ray needs Ray, which is not installed: pip install 'phyplan[ray]'" in capsys.readouterr().err


def test_ctrl_c_exits_130_keeping_finished_contexts_and_a_rerun_says_what_it_resumes(tmp_path, monkeypatch, capsys):
    play = harness._play_context

    def interrupted_in_the_second_context(session, env, unit, index):
        if index == 1:
            raise KeyboardInterrupt
        return play(session, env, unit, index)

    monkeypatch.setattr(harness, "_play_context", interrupted_in_the_second_context)
    command = [*TINY, "--contexts", "2", "--results", str(tmp_path)]
    with pytest.raises(SystemExit) as exit_info:
        evaluate.main(command)
    assert exit_info.value.code == 130
    assert ("interrupted: every finished unit and context is kept; rerun the same command to resume"
            in capsys.readouterr().err)
    monkeypatch.setattr(harness, "_play_context", play)
    assert evaluate.main(command) == 0
    assert "resuming random/Launch/seed0 (ideal setting): 1/2 contexts done" in capsys.readouterr().out.splitlines()


# --- D: docs and help say what happens ----------------------------------------------------------------------
def test_leaderboard_help_shows_each_presets_defaults(capsys):
    with pytest.raises(SystemExit):
        leaderboard.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: the preset's: quick realistic, paper ideal and realistic)" in text
    assert "results folder (default: the preset's: quick results, paper leaderboard_results)" in text
    assert "contexts per task (default: the preset's: quick 5, paper 30)" in text
    assert "minutes" not in PRESETS["quick"].summary and "README" in PRESETS["quick"].summary


def test_eval_defaults_to_the_quick_presets_setting(capsys):
    with pytest.raises(SystemExit):
        evaluate.main(["--help"])
    assert f"(default: {PRESETS['quick'].settings[0]})" in " ".join(capsys.readouterr().out.split())


def test_a_refused_trial_budget_prints_no_figure_of_the_stored_one(tmp_path, capsys):
    run_unit(random_unit(tmp_path, trials=2))
    assert evaluate.main([*TINY, "--results", str(tmp_path)]) == 1  # --trials 1 on a 2-trial unit
    captured = capsys.readouterr()
    assert "regret after" not in captured.out
    assert "trials: stored 2, requested 1" in captured.err and "--force" in captured.err


def test_collect_on_an_empty_folder_says_where_it_looked(tmp_path, capsys):
    code = leaderboard.main(["--collect", "--tasks", "Launch", "--results", str(tmp_path)])
    captured = capsys.readouterr()
    assert code == 1 and "nothing to tabulate: no results for the realistic setting" in captured.err
    assert f"the realistic setting: none in {tmp_path / 'realistic' / 'test'}" in captured.out
    assert not (tmp_path / "realistic" / "leaderboard").exists()


def test_collect_says_when_it_uses_fewer_contexts_than_the_files_hold(tmp_path, capsys):
    write_unit(tmp_path, "random", "Launch", [context(index, [0.5]) for index in range(3)])
    code = leaderboard.main(["--collect", "--agents", "random", "--tasks", "Launch", "--contexts", "2", "--setting",
                             "ideal", "--results", str(tmp_path)])
    assert code == 0
    assert ("ideal setting: the table uses 2 of the 3 contexts on disk per task (--contexts 3 uses them all)"
            in capsys.readouterr().out.splitlines())


def test_a_row_with_some_results_names_the_missing_tasks(tmp_path):
    write_unit(tmp_path, "random", "Launch", [context(0, [0.5])])
    specs = [AgentSpec("random", RANDOM, "r"), AgentSpec("idle", RANDOM, "never run")]
    rows = collect(tmp_path, "test", specs, ["Launch", "Bounce"], [0], 1, paper_only_rows=False)
    table = report.regret_table({"ideal": rows}, ["Launch", "Bounce"])
    assert next(line for line in table if line.startswith("| random |")).endswith("| results missing for Bounce |")
    assert next(line for line in table if line.startswith("| idle |")).endswith("| no results yet |")

