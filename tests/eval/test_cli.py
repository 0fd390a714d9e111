"""The CLIs' surface: either option spelling, task names in any case or as env ids, help with examples,
--version, one-line messages for missing optional packages, no progress redraws in a log, summaries."""
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from phyplan_agents import Agent, AgentCapabilities, ConstructionControls, UnitSpec, run_unit
from phyplan_agents.eval import evaluate, leaderboard
from phyplan_agents.eval.cli import parse_tasks
from phyplan_agents.eval.executors import RayExecutor

REPO = Path(__file__).resolve().parents[2]


def run_cli(module: str, *args: str, blocked: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    """``python -m phyplan_agents.eval.<module> args`` with the packages ``blocked`` made unimportable."""
    code = textwrap.dedent(f"""
        import runpy, sys

        class Blocker:  # as if these packages were not installed
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in {blocked!r}:
                    raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)

        sys.meta_path.insert(0, Blocker())
        sys.argv = ["{module}", *{list(args)!r}]
        runpy.run_module("phyplan_agents.eval.{module}", run_name="__main__")
    """)
    return subprocess.run([sys.executable, "-c", code], env=dict(os.environ, PYTHONPATH=str(REPO)),
                          capture_output=True, text=True, timeout=300)


def test_tasks_in_any_case_or_as_env_ids():
    assert parse_tasks(["launch", "BRIDGE", "phyplan/Slide-v0", "Launch"]) == ["Launch", "Bridge", "Slide"]
    assert parse_tasks(["ALL"])[0] == "Bounce"
    with pytest.raises(ValueError, match=r"unknown task\(s\) \['Throw'\]"):
        parse_tasks(["Throw"])


@pytest.mark.parametrize("main", [evaluate.main, leaderboard.main])
def test_help_shows_examples_and_no_restructured_text(main, capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    assert "examples:" in text and "``" not in text and "--agent AGENT" in text and "--agents" in text
    assert "--task TASK" in text and "--tasks" in text


@pytest.mark.parametrize("main", [evaluate.main, leaderboard.main])
def test_version_names_the_package_and_its_stack(main, capsys):
    with pytest.raises(SystemExit):
        main(["--version"])
    text = capsys.readouterr().out
    assert "phyplan 0." in text and "Python 3." in text and "mujoco" in text


def test_a_missing_optional_package_is_one_line_naming_the_extra(tmp_path):
    by_name = run_cli("evaluate", "--agent", "dqn", "--task", "Launch", "--results", str(tmp_path),
                      blocked=("torch",))
    assert by_name.returncode == 2 and "Traceback" not in by_name.stderr
    assert "needs the Python package(s) torch" in by_name.stderr and "pip install 'phyplan[agents]'" in by_name.stderr
    # A registered agent's class path is that agent (its spec, whose check names the extra).
    registered = run_cli("evaluate", "--agent", "baselines.dqn_agent:DQNAgent", "--task", "Launch", blocked=("torch",))
    assert registered.returncode == 2 and "agent 'dqn' cannot run here" in registered.stderr
    by_path = run_cli("evaluate", "--agent", "baselines.dqn_agent:QNetwork", "--task", "Launch", blocked=("torch",))
    assert by_path.returncode == 2 and "Traceback" not in by_path.stderr
    assert "needs the Python package 'torch'" in by_path.stderr and "phyplan[agents]" in by_path.stderr


@pytest.mark.parametrize("path, module", [("nosuchmodule:Agent", "nosuchmodule"),
                                          ("phyplan_agents.nosuchmodule:Agent", "phyplan_agents.nosuchmodule")])
def test_a_module_that_is_not_there_is_named_without_the_extras_hint(path, module, capsys):
    with pytest.raises(SystemExit) as exit_info:
        evaluate.main(["--agent", path, "--task", "Launch"])
    error = capsys.readouterr().err
    assert exit_info.value.code == 2 and f"cannot import module {module!r}" in error
    assert "phyplan[agents]" not in error and "needs the Python package" not in error


def test_base_install_leaderboard_skips_plots_and_tests_in_one_line_each(tmp_path):
    done = run_cli("evaluate", "--agents", "random", "random-tools", "--task", "Launch", "--contexts", "2",
                   "--trials", "1", "--results", str(tmp_path))  # not a TTY: no progress redraws in the log
    assert done.returncode == 0, done.stderr
    assert "\r" not in done.stderr and "\r" not in done.stdout
    # Both CLIs default to the quick preset's setting, so the default collect finds phyplan-eval's results.
    done = run_cli("leaderboard", "--collect", "--agents", "random", "random-tools", "--tasks", "Launch",
                   "--contexts", "2", "--results", str(tmp_path), blocked=("matplotlib", "scipy"))
    assert done.returncode == 0 and "Traceback" not in done.stderr
    assert done.stderr.strip() == "matplotlib is not installed: plots skipped (pip install 'phyplan[agents]' adds it)"
    tables = tmp_path / "realistic" / "leaderboard"
    assert sorted(path.name for path in tables.iterdir()) == ["leaderboard.csv", "leaderboard.md", "summary.md"]
    assert "scipy is not installed, so no tests" in (tables / "leaderboard.md").read_text()
    assert f"wrote the realistic setting's leaderboard: {tables / 'leaderboard.md'}" in done.stdout
    assert f"the realistic setting: 2 agent(s) in {tmp_path / 'realistic' / 'test'}" in done.stdout


class AlwaysRaises(Agent):
    capabilities = AgentCapabilities(chooses_tools=False)

    def reset(self, task, obs, seed):
        raise RuntimeError("no endpoint answered")

    def act(self, obs):
        raise AssertionError("never reached")


class MidRange(Agent):
    capabilities = AgentCapabilities(chooses_tools=False)

    def reset(self, task, obs, seed):
        self.controls = ConstructionControls(task)

    def act(self, obs):
        return self.controls.action(0.5 * (self.controls.low + self.controls.high))


def test_summaries_of_a_failed_unit_and_of_a_one_context_unit(tmp_path):
    failed = UnitSpec(agent="raises", entry_point=AlwaysRaises, task="Launch", contexts=1, trials=1,
                      results_root=str(tmp_path))
    run_unit(failed)
    text = evaluate.unit_summary(failed)
    assert "every context failed (1/1)" in text and "no endpoint answered" in text
    assert "counted at regret 1.000" in text and "success" not in text
    single = UnitSpec(agent="mid", entry_point=MidRange, task="Launch", contexts=1, trials=1,
                      results_root=str(tmp_path))
    run_unit(single)
    text = evaluate.unit_summary(single)
    assert "regret after 1 trials" in text and "nan" not in text and "+-" not in text


class FakeRay:
    """Records ``ray.init``'s arguments instead of starting Ray."""

    def __init__(self):
        self.init_kwargs = None

    def is_initialized(self):
        return False

    def init(self, **kwargs):
        self.init_kwargs = kwargs

    def cluster_resources(self):
        return {"CPU": 3.0}


@pytest.mark.parametrize("address, expected, where", [
    (None, {"address": "local", "num_cpus": 2}, "a private local Ray instance (3 CPUs)"),
    ("ray://head:10001", {"address": "ray://head:10001"}, "the Ray cluster at ray://head:10001 (3 CPUs)"),
])
def test_ray_starts_a_private_instance_unless_told_of_a_cluster(monkeypatch, address, expected, where):
    fake = FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake)
    if address is None:
        monkeypatch.delenv("RAY_ADDRESS", raising=False)
    else:
        monkeypatch.setenv("RAY_ADDRESS", address)
    executor = RayExecutor(num_cpus=2)
    assert fake.init_kwargs == expected and executor.where == where
