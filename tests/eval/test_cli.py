"""phyplan-eval's surface: task names in any case or as env ids, the run as a module, the fit budget
option, workers, one-line messages for missing optional packages, summaries, and where Ray runs.
(What both CLIs share is tested with the leaderboard's, in ``tests/leaderboard``.)"""
import argparse
import os
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor

import pytest

from phyplan_agents import Agent, AgentCapabilities, ConstructionControls, UnitSpec, get_agent, run_unit
from phyplan_agents.eval import evaluate
from phyplan_agents.eval.cli import add_run_arguments, executor_for, parse_tasks, units_for
from phyplan_agents.eval.executors import InProcessExecutor, RayExecutor, usable_cores
from tests.eval.helpers import run_cli

EVALUATE = "phyplan_agents.eval.evaluate"


def test_tasks_in_any_case_or_as_env_ids():
    assert parse_tasks(["launch", "BRIDGE", "phyplan/Slide-v0", "Launch"]) == ["Launch", "Bridge", "Slide"]
    assert parse_tasks(["ALL"])[0] == "Bounce"
    with pytest.raises(ValueError, match=r"unknown task\(s\) \['Throw'\]"):
        parse_tasks(["Throw"])


def test_eval_cli_runs_as_a_module_and_reports(tmp_path):
    completed = subprocess.run(
        [sys.executable, "-m", EVALUATE, "--agent", "random", "--task", "Launch", "--contexts", "1",
         "--trials", "1", "--results", str(tmp_path), "--no-progress"], capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    assert "random" in completed.stdout and "regret after 1 trials" in completed.stdout
    assert (tmp_path / "realistic" / "test" / "random" / "Launch" / "seed0.json").exists()  # the default setting


def test_fit_budget_option_overrides_only_the_training_agents():
    parser = argparse.ArgumentParser()
    add_run_arguments(parser, contexts=2)
    specs = [get_agent("random"), get_agent("dqn")]
    default = {u.agent: u.fit_budget for u in units_for(parser.parse_args([]), specs, ["Launch"])}
    paper = {u.agent: u.fit_budget for u in units_for(parser.parse_args(["--fit-budget", "1000"]), specs, ["Launch"])}
    assert default == {"random": 0, "dqn": get_agent("dqn").fit_budget} and paper == {"random": 0, "dqn": 1000}
    with pytest.raises(SystemExit):
        parser.parse_args(["--fit-budget", "-5"])


def test_workers_default_to_the_usable_cores_and_never_outnumber_the_units(monkeypatch):
    parser = argparse.ArgumentParser()
    add_run_arguments(parser)
    assert parser.parse_args([]).workers == usable_cores() >= 1
    assert f"the usable cores, {usable_cores()} here" in " ".join(parser.format_help().split())
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 3, 5}, raising=False)
    assert usable_cores() == 3  # the affinity (taskset, a container), not every core of the machine
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 7)
    assert usable_cores() == 7
    args = argparse.Namespace(executor="process", workers=4)
    assert isinstance(executor_for(args, ["one unit"]), InProcessExecutor)
    pool = executor_for(args, ["a", "b"])
    assert isinstance(pool, ProcessPoolExecutor) and pool._max_workers == 2
    pool.shutdown()
    assert isinstance(executor_for(argparse.Namespace(executor="process", workers=1), ["a", "b"]), InProcessExecutor)
    with pytest.raises(ValueError, match="workers must be a positive integer"):
        executor_for(argparse.Namespace(executor="process", workers=0), ["a", "b"])


def test_a_missing_optional_package_is_one_line_naming_the_extra(tmp_path):
    by_name = run_cli(EVALUATE, "--agent", "dqn", "--task", "Launch", "--results", str(tmp_path),
                      blocked=("torch",))
    assert by_name.returncode == 2 and "Traceback" not in by_name.stderr
    assert "needs the Python package(s) torch" in by_name.stderr and "pip install 'phyplan[agents]'" in by_name.stderr
    # A registered agent's class path is that agent (its spec, whose check names the extra).
    registered = run_cli(EVALUATE, "--agent", "baselines.dqn_agent:DQNAgent", "--task", "Launch", blocked=("torch",))
    assert registered.returncode == 2 and "agent 'dqn' cannot run here" in registered.stderr
    by_path = run_cli(EVALUATE, "--agent", "baselines.dqn_agent:QNetwork", "--task", "Launch", blocked=("torch",))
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
