"""A broken agent fails its context, with the error recorded, and the sweep goes on.

One sweep runs every broken agent and then a working one; each test reads its agent's results.
"""
import os
import time
from pathlib import Path

import numpy as np
import pytest

from phyplan_agents import Agent, AgentCapabilities, ConstructionControls, UnitSpec, run_sweep
from phyplan_agents.eval import results

TRIAL_TIMEOUT_S = 10.0  # generous: a loaded CI machine builds envs slowly inside act()
MARKERS = "PHYPLAN_TEST_MARKERS"  # a folder: a marker there means "already misbehaved once"


class MidRange(Agent):
    capabilities = AgentCapabilities(chooses_tools=False)

    def reset(self, task, obs, seed):
        self.controls = ConstructionControls(task)
        self.contexts_seen = getattr(self, "contexts_seen", 0) + 1

    def act(self, obs):
        return self.controls.action(0.5 * (self.controls.low + self.controls.high))


class RaisesInFirstContext(MidRange):
    def act(self, obs):
        if self.contexts_seen == 1:
            raise ZeroDivisionError("planner divided by zero")
        return super().act(obs)


class HangsOnce(MidRange):
    """Hangs in its first act() ever; the marker tells the restarted process not to."""

    def act(self, obs):
        marker = Path(os.environ[MARKERS]) / "hung"
        if not marker.exists():
            marker.touch()
            time.sleep(3600)
        return super().act(obs)


class DiesInFirstContext(MidRange):
    def act(self, obs):
        marker = Path(os.environ[MARKERS]) / "died"
        if not marker.exists():
            marker.touch()
            os._exit(3)
        return super().act(obs)


class WrongShape(MidRange):
    def act(self, obs):
        return {"tools": self.controls.construction, "controls": np.zeros(2)}


class PicksOtherTools(MidRange):
    """Declares chooses_tools=False but swaps in another pendulum."""

    def act(self, obs):
        action = super().act(obs)
        action["tools"] = np.array([7])
        return action


class StepsTheRealEnvInAct(MidRange):
    """Keeps fit's make_env and rehearses on a real env of its own before committing an action."""

    capabilities = AgentCapabilities(chooses_tools=False, trains=True)

    def fit(self, task_id, budget, seed, make_env):
        self.make_env = make_env

    def act(self, obs):
        env = self.make_env()
        env.reset()
        env.step(super().act(obs))
        return super().act(obs)


class TrainsWithoutFit(MidRange):
    capabilities = AgentCapabilities(chooses_tools=False, trains=True)


BROKEN = (RaisesInFirstContext, HangsOnce, DiesInFirstContext, WrongShape, PicksOtherTools, StepsTheRealEnvInAct,
          TrainsWithoutFit)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("results")
    units = [UnitSpec(agent=cls.__name__, entry_point=cls, task="Launch", contexts=2, trials=2,
                      trial_timeout_s=TRIAL_TIMEOUT_S, results_root=str(root)) for cls in (*BROKEN, MidRange)]
    started = time.perf_counter()
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(MARKERS, str(tmp_path_factory.mktemp("markers")))  # agent processes inherit it
        run_sweep(units, progress=False)
    return {unit.agent: results.read_json(unit.path) for unit in units}, time.perf_counter() - started


def statuses(data):
    return [context["status"] for context in data["contexts"]]


def error(data, index=0):
    return data["contexts"][index]["error"]


def test_an_exception_fails_only_its_context(sweep):
    data = sweep[0]["RaisesInFirstContext"]
    assert statuses(data) == ["failed", "ok"]
    assert "act() raised ZeroDivisionError: planner divided by zero" in error(data)
    assert "test_harness_failures.py" in error(data)  # where it was raised


def test_a_hung_agent_is_killed_at_the_deadline_and_restarted(sweep):
    data, elapsed = sweep
    hung = data["HangsOnce"]
    assert statuses(hung) == ["failed", "ok"]
    assert f"act() did not return within {TRIAL_TIMEOUT_S:g} s" in error(hung)
    assert elapsed < 600  # the one-hour sleep did not hold up the sweep


def test_a_dying_agent_process_fails_its_context(sweep):
    data = sweep[0]["DiesInFirstContext"]
    assert statuses(data) == ["failed", "ok"]
    assert "the agent process died during act() (exit code 3)" in error(data)


def test_a_malformed_action_fails_the_context(sweep):
    data = sweep[0]["WrongShape"]
    assert statuses(data) == ["failed", "failed"]
    assert "malformed action" in error(data) and "controls'] must have shape (4,)" in error(data)
    assert data["contexts"][0]["trials"] == []  # the env never ran it


def test_breaking_declared_capabilities_fails_the_context(sweep):
    data = sweep[0]["PicksOtherTools"]
    assert statuses(data) == ["failed", "failed"]
    assert "chooses_tools=False" in error(data) and "returned tools (7,)" in error(data)


def test_real_trials_outside_the_budget_are_caught(sweep):
    data = sweep[0]["StepsTheRealEnvInAct"]
    assert statuses(data) == ["failed", "failed"]
    assert "ran 1 real trials inside act()" in error(data)


def test_an_agent_that_cannot_be_built_fails_every_context(sweep):
    data = sweep[0]["TrainsWithoutFit"]
    assert statuses(data) == ["failed", "failed"]
    assert "declares trains=True but does not implement fit" in error(data, 0)
    assert "setup failed earlier in this unit" in error(data, 1)


def test_the_sweep_went_on_to_the_working_agent(sweep):
    assert statuses(sweep[0]["MidRange"]) == ["ok", "ok"]
    assert all(len(c["trials"]) == 2 for c in sweep[0]["MidRange"]["contexts"])
