"""What the leaderboard says (issue 19): the MuJoCo warning, skipped agents, one line instead of a
traceback for bad files and unwritable folders, help that names each preset's defaults, what --collect
found and used."""
import os

import pytest

from phyplan_agents.eval import evaluate, provenance, results
from phyplan_agents.eval.registry import AgentSpec
from phyplan_agents.leaderboard import cli, report
from phyplan_agents.leaderboard.aggregate import collect
from phyplan_agents.leaderboard.presets import PRESETS
from phyplan_envs._version import MUJOCO_VERSION
from tests.eval.helpers import RANDOM, truncate
from tests.support.synthetic_results import context, write_unit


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


def test_the_header_warns_when_the_installed_mujoco_is_not_the_results_one(tmp_path, mujoco_installed, capsys):
    with_mujoco(write_unit(tmp_path, "random", "Launch", [context(0, [0.5])]), MUJOCO_VERSION)
    code = cli.main(["--collect", "--agents", "random", "--tasks", "Launch", "--contexts", "1", "--setting",
                     "ideal", "--results", str(tmp_path)])
    assert code == 0
    assert (f"warning: MuJoCo 4.2.0 is installed; the results in {tmp_path} were recorded with {MUJOCO_VERSION}, so "
            "rerun trials may land millimetres to centimetres apart and table cells move within their errors "
            "(docs/tasks.md, 'MuJoCo versions')") in capsys.readouterr().err


def test_a_fresh_run_is_compared_with_the_pinned_mujoco(tmp_path, mujoco_installed, monkeypatch, capsys):
    monkeypatch.setattr(cli, "run_units", lambda args, units, executor: None)  # nothing needs to run
    cli.main(["--agents", "random", "--tasks", "Launch", "--contexts", "1", "--results", str(tmp_path)])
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


def test_the_leaderboard_names_every_agent_it_skips(tmp_path, monkeypatch, capsys):
    unavailable = AgentSpec("offline", RANDOM, "needs a server", availability=lambda: (False, "no server here"))
    registered = cli.get_agent
    monkeypatch.setattr(cli, "get_agent", lambda name: unavailable if name == "offline" else registered(name))
    monkeypatch.setattr(cli, "run_units", lambda args, units, executor: None)
    cli.main(["--agents", "random", "offline", "--tasks", "Launch", "--results", str(tmp_path)])
    out = capsys.readouterr().out
    assert "skipping offline: no server here" in out.splitlines() and "skipping random" not in out


def test_a_truncated_result_file_is_named_in_one_line(tmp_path, capsys):
    path = write_unit(tmp_path, "random", "Launch", [context(0, [0.5])])
    truncate(path)
    code = cli.main(["--collect", "--agents", "random", "--tasks", "Launch", "--contexts", "1", "--setting",
                     "ideal", "--results", str(tmp_path)])
    assert code == 2 and f"{path} is not valid JSON" in capsys.readouterr().err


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
        code = cli.main(["--collect", "--agents", "random", "--tasks", "Launch", "--contexts", "1",
                         "--setting", "ideal", "--results", str(tmp_path)])
    finally:
        tmp_path.chmod(0o755)
    error = capsys.readouterr().err
    assert code == 2 and f"cannot write {tmp_path / 'leaderboard'}" in error and "give --out a writable folder" in error


def test_leaderboard_help_shows_each_presets_defaults(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: the preset's: quick realistic, paper ideal and realistic)" in text
    assert "results folder (default: the preset's: quick results, paper leaderboard_results)" in text
    assert "contexts per task (default: the preset's: quick 5, paper 30)" in text
    assert "minutes" not in PRESETS["quick"].summary and "README" in PRESETS["quick"].summary


def test_eval_defaults_to_the_quick_presets_setting(capsys):
    with pytest.raises(SystemExit):
        evaluate.main(["--help"])
    assert f"(default: {PRESETS['quick'].settings[0]})" in " ".join(capsys.readouterr().out.split())


def test_collect_on_an_empty_folder_says_where_it_looked(tmp_path, capsys):
    code = cli.main(["--collect", "--tasks", "Launch", "--results", str(tmp_path)])
    captured = capsys.readouterr()
    assert code == 1 and "nothing to tabulate: no results for the realistic setting" in captured.err
    assert f"the realistic setting: none in {tmp_path / 'realistic' / 'test'}" in captured.out
    assert not (tmp_path / "realistic" / "leaderboard").exists()


def test_collect_says_when_it_uses_fewer_contexts_than_the_files_hold(tmp_path, capsys):
    write_unit(tmp_path, "random", "Launch", [context(index, [0.5]) for index in range(3)])
    code = cli.main(["--collect", "--agents", "random", "--tasks", "Launch", "--contexts", "2", "--setting",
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
