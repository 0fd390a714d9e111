"""The freeze record and the test seed's draw: each step refuses what the protocol forbids."""
import json
import subprocess

import pytest

from phyplan_agents.eval import provenance
from phyplan_agents.eval.registry import AgentSpec, get_agent
from phyplan_agents.leaderboard import freeze, presets

RANDOM = get_agent("random")
RANDOM_TOOLS = get_agent("random-tools")


def git(root, *args):
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=root, check=True,
                   capture_output=True)


@pytest.fixture
def checkout(tmp_path):
    """A clean git checkout with a file of running code, a doc, and where the freeze record goes."""
    (tmp_path / "phyplan_agents" / "phyplan").mkdir(parents=True)
    (tmp_path / "phyplan_agents" / "phyplan" / "agent.py").write_text("depth = 20\n")
    (tmp_path / "docs.md").write_text("notes\n")
    git(tmp_path, "init", "-q")
    git(tmp_path, "add", ".")
    git(tmp_path, "commit", "-q", "-m", "agents final")
    yield tmp_path
    provenance.git_commit.cache_clear()


def committed(root, message):
    git(root, "add", ".")
    git(root, "commit", "-q", "-m", message)
    provenance.git_commit.cache_clear()


def test_the_record_names_each_agents_hash_as_its_result_files_will(checkout):
    path = checkout / "leaderboard_results" / "freeze.json"
    record = freeze.record_freeze(path, checkout, [RANDOM, RANDOM_TOOLS], 1000)
    assert json.loads(path.read_text()) == record and record["test_seed"] is None
    assert record["commit"] == provenance.git_commit.__wrapped__(checkout).removesuffix("+dirty")  # the record is new
    assert record["agents"]["random"]["fit_budget"] == 0  # only trainers get the preset's budget
    from phyplan_agents.eval import configuration
    assert record["agents"]["random"]["hash"] == configuration.configuration_hash(RANDOM.entry_point, None, 0)
    assert freeze.mismatches(record, [RANDOM, RANDOM_TOOLS]) == []


def test_a_dirty_tree_cannot_be_frozen(checkout):
    (checkout / "phyplan_agents" / "new.py").write_text("x = 1\n")  # untracked, not ignored: it runs
    provenance.git_commit.cache_clear()
    with pytest.raises(freeze.FreezeError, match="the tree has changes"):
        freeze.record_freeze(checkout / "freeze.json", checkout, [RANDOM], 1000)


def test_the_seed_is_drawn_once_after_the_committed_freeze_and_only_if_nothing_that_runs_changed(checkout):
    path = checkout / "leaderboard_results" / "freeze.json"
    freeze.record_freeze(path, checkout, [RANDOM], 1000)
    with pytest.raises(freeze.FreezeError, match="tree has changes"):  # the record itself is not committed yet
        freeze.draw_test_seed(path, checkout, [RANDOM])
    committed(checkout, "Freeze")
    (checkout / "docs.md").write_text("more notes\n")  # documentation may change after the freeze
    committed(checkout, "docs")
    seed = freeze.draw_test_seed(path, checkout, [RANDOM])
    assert 0 <= seed < freeze.SEED_RANGE
    drawn = json.loads(path.read_text())["test_seed"]
    assert drawn["seed"] == seed and drawn["commit"] == provenance.git_commit.__wrapped__(checkout).removesuffix("+dirty")
    assert presets.frozen_test_seed(path) == seed
    committed(checkout, "Test seed")
    with pytest.raises(freeze.FreezeError, match="already drawn"):
        freeze.draw_test_seed(path, checkout, [RANDOM])


def test_no_seed_is_drawn_after_a_change_of_the_code_that_runs(checkout):
    path = checkout / "leaderboard_results" / "freeze.json"
    freeze.record_freeze(path, checkout, [RANDOM], 1000)
    committed(checkout, "Freeze")
    (checkout / "phyplan_agents" / "phyplan" / "agent.py").write_text("depth = 21\n")
    committed(checkout, "tune after the freeze")
    with pytest.raises(freeze.FreezeError, match="phyplan_agents/phyplan/agent.py"):
        freeze.draw_test_seed(path, checkout, [RANDOM])
    assert presets.frozen_test_seed(path) is None


def test_tasks_added_after_the_freeze_are_recorded_and_fix_the_code_from_then_on(checkout):
    path = checkout / "leaderboard_results" / "freeze.json"
    record = freeze.record_freeze(path, checkout, [RANDOM], 1000, tasks=["Launch", "Slide"])
    assert record["tasks"] == ["Launch", "Slide"] and record["added_tasks"] == []
    committed(checkout, "Freeze")
    with pytest.raises(freeze.FreezeError, match="no task was registered since the freeze"):
        freeze.add_tasks(path, checkout, [RANDOM], tasks=["Launch", "Slide"])
    (checkout / "phyplan_envs").mkdir()
    (checkout / "phyplan_envs" / "cascade.py").write_text("held_out = True\n")  # a task lands: env code
    (checkout / "phyplan_agents" / "eval").mkdir()
    (checkout / "phyplan_agents" / "eval" / "cli.py").write_text("tasks = 'all'\n")  # and the CLI learns to run it
    committed(checkout, "a held-out task")
    with pytest.raises(freeze.FreezeError, match="2 file.s. of the code that runs changed since the freeze"):
        freeze.draw_test_seed(path, checkout, [RANDOM])
    assert freeze.add_tasks(path, checkout, [RANDOM], tasks=["Launch", "Slide", "Cascade"]) == ["Cascade"]
    added = json.loads(path.read_text())["added_tasks"]
    assert [entry["tasks"] for entry in added] == [["Cascade"]]
    assert added[0]["commit"] == provenance.git_commit.__wrapped__(checkout).removesuffix("+dirty")
    committed(checkout, "Held-out tasks after the freeze")
    assert 0 <= freeze.draw_test_seed(path, checkout, [RANDOM]) < freeze.SEED_RANGE  # nothing ran changed since


def test_no_task_is_added_once_an_agent_changed(checkout):
    path = checkout / "leaderboard_results" / "freeze.json"
    freeze.record_freeze(path, checkout, [RANDOM], 1000, tasks=["Launch"])
    committed(checkout, "Freeze")
    (checkout / "phyplan_agents" / "phyplan" / "agent.py").write_text("depth = 21\n")  # tuned with the new task in sight
    committed(checkout, "a task and a tuning")
    with pytest.raises(freeze.FreezeError, match="agents' code changed since the freeze.*phyplan_agents/phyplan/agent.py"):
        freeze.add_tasks(path, checkout, [RANDOM], tasks=["Launch", "Cascade"])


def test_an_agent_that_builds_differently_or_is_new_is_named(checkout):
    record = freeze.record_freeze(checkout / "freeze.json", checkout, [RANDOM], 1000)
    moved = AgentSpec("random", RANDOM_TOOLS.entry_point, "another agent under the frozen name")
    assert freeze.mismatches(record, [moved, RANDOM_TOOLS]) == [
        "random-tools: registered after the freeze",
        f"random: configuration hash {freeze.agent_record(moved, 0)['hash']} (weights None), frozen as "
        f"{record['agents']['random']['hash']} (weights None)"]
    assert freeze.mismatches(record, []) == ["random: frozen, but no longer registered"]


def test_the_paper_preset_takes_the_drawn_seed(monkeypatch):
    monkeypatch.setattr(presets, "frozen_test_seed", lambda: 12345)
    assert presets.get_preset("paper").test_seed == 12345
    assert presets.get_preset("quick").test_seed == presets.CONTEXT_SEED  # not a frozen protocol
    monkeypatch.setattr(presets, "frozen_test_seed", lambda: None)
    assert presets.get_preset("paper").test_seed == presets.PAPER_TEST_SEED


def test_this_projects_agents_are_frozen_and_others_are_not():
    names = {spec.name for spec in freeze.own_agents()}
    assert {"random", "phyplan", "dqn"} <= names


def test_the_command_says_in_one_line_what_is_missing(tmp_path, capsys):
    assert freeze.main(["check", "--file", str(tmp_path / "freeze.json")]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and "no freeze record at" in error and "freeze record" in error


def test_every_agent_builds_as_the_committed_freeze_record_says():
    from pathlib import Path

    committed_record = Path(__file__).resolve().parents[2] / presets.FREEZE_FILE
    if not committed_record.exists():
        pytest.skip("no freeze record committed yet (python -m phyplan_agents.leaderboard.freeze record)")
    assert freeze.mismatches(json.loads(committed_record.read_text()), freeze.own_agents()) == []
