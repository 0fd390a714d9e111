"""What both CLIs share (help with examples, --version), and the leaderboard on a base install."""
import pytest

from phyplan_agents.eval import evaluate
from phyplan_agents.leaderboard import cli
from tests.eval.helpers import run_cli


@pytest.mark.parametrize("main", [evaluate.main, cli.main])
def test_help_shows_examples_and_no_restructured_text(main, capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    assert "examples:" in text and "``" not in text and "--agent AGENT" in text and "--agents" in text
    assert "--task TASK" in text and "--tasks" in text


@pytest.mark.parametrize("main", [evaluate.main, cli.main])
def test_version_names_the_package_and_its_stack(main, capsys):
    with pytest.raises(SystemExit):
        main(["--version"])
    text = capsys.readouterr().out
    assert "phyplan 0." in text and "Python 3." in text and "mujoco" in text


def test_base_install_leaderboard_skips_plots_and_tests_in_one_line_each(tmp_path):
    done = run_cli("phyplan_agents.eval.evaluate", "--agents", "random", "random-tools", "--task", "Launch",
                   "--contexts", "2", "--trials", "1", "--results", str(tmp_path))  # not a TTY: no redraws in the log
    assert done.returncode == 0, done.stderr
    assert "\r" not in done.stderr and "\r" not in done.stdout
    # Both CLIs default to the quick preset's setting, so the default collect finds phyplan-eval's results.
    done = run_cli("phyplan_agents.leaderboard", "--collect", "--agents", "random", "random-tools", "--tasks", "Launch",
                   "--contexts", "2", "--results", str(tmp_path), blocked=("matplotlib", "scipy"))
    assert done.returncode == 0 and "Traceback" not in done.stderr
    assert done.stderr.strip() == "matplotlib is not installed: plots skipped (pip install 'phyplan[agents]' adds it)"
    tables = tmp_path / "realistic" / "leaderboard"
    assert sorted(path.name for path in tables.iterdir()) == ["leaderboard.csv", "leaderboard.md", "summary.md"]
    assert "scipy is not installed, so no tests" in (tables / "leaderboard.md").read_text()
    assert f"wrote the realistic setting's leaderboard: {tables / 'leaderboard.md'}" in done.stdout
    assert f"the realistic setting: 2 agent(s) in {tmp_path / 'realistic' / 'test'}" in done.stdout
