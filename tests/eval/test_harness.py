"""The harness: identical contexts for every agent, the trial budget, what a trial records, fit accounting.

The fake agents are top-level classes: the harness builds them in a spawned process, which
imports this module by name.
"""
import multiprocessing

import gymnasium as gym
import numpy as np
import pytest

from phyplan_agents import Agent, AgentCapabilities, ConstructionControls, UnitSpec, context_goal, run_unit
from phyplan_agents.eval import harness, results
from phyplan_agents.eval.contexts import agent_seed


class MidRangeAgent(Agent):
    """Always the reference construction at mid-range controls; reports made-up proxy calls."""

    capabilities = AgentCapabilities(chooses_tools=False)

    def reset(self, task, obs, seed):
        self.controls = ConstructionControls(task)
        self.proxy_calls += 3

    def act(self, obs):
        self.proxy_calls += 7
        return self.controls.action(0.5 * (self.controls.low + self.controls.high))

    def observe(self, action, reward, outcome_xy, obs):
        self.proxy_calls += 2


class SeedEcho(Agent):
    """Random controls from the seed ``reset`` hands over (so its results show which seed it got)."""

    capabilities = AgentCapabilities(chooses_tools=False)

    def reset(self, task, obs, seed):
        self.rng = np.random.default_rng(seed)
        self.controls = ConstructionControls(task)

    def act(self, obs):
        return self.controls.sample(self.rng)


class FittingAgent(SeedEcho):
    """Spends 3 real trials in fit through the harness's make_env, then plays randomly."""

    capabilities = AgentCapabilities(chooses_tools=False, trains=True)
    trials_in_fit = 3

    def fit(self, task_id, budget, seed, make_env):
        env = make_env(max_trials=self.trials_in_fit)
        env.reset(seed=seed)
        for _ in range(self.trials_in_fit):
            env.step(env.action_space.sample())


class GreedyFittingAgent(FittingAgent):
    trials_in_fit = 4


def step_twice(make_env):
    env = make_env()
    env.reset(seed=0)
    for _ in range(2):
        env.step(env.action_space.sample())


class SubprocessFittingAgent(SeedEcho):
    """Trains in a spawned subprocess (as SubprocVecEnv would): make_env counts its trials there too."""

    capabilities = AgentCapabilities(chooses_tools=False, trains=True)

    def fit(self, task_id, budget, seed, make_env):
        worker = multiprocessing.get_context("spawn").Process(target=step_twice, args=(make_env,))
        worker.start()
        worker.join()


def unit(tmp_path, entry_point, **options) -> UnitSpec:
    options = {"agent": entry_point.__name__, "task": "Launch", "contexts": 2, "results_root": str(tmp_path),
               **options}
    return UnitSpec(entry_point=entry_point, **options)


def test_contexts_are_fixed_per_task_split_and_index():
    goal = context_goal("Launch", "test", 3)
    np.testing.assert_array_equal(goal, context_goal("Launch", "test", 3))
    assert not np.allclose(goal, context_goal("Launch", "test", 4))
    assert not np.allclose(goal, context_goal("Launch", "dev", 3))
    assert not np.allclose(context_goal("Slide", "test", 3), goal)
    radius = np.hypot(*goal)  # Launch: d ~ U(0.3, 0.6) in the third quadrant
    assert 0.3 <= radius <= 0.6 and np.all(goal <= 0)
    assert agent_seed(0, "Launch", "test", 3) == agent_seed(0, "Launch", "test", 3) != agent_seed(1, "Launch", "test", 3)
    with pytest.raises(ValueError, match="split must be one of"):
        context_goal("Launch", "train", 0)
    with pytest.raises(ValueError, match="unknown task 'Throw'"):
        context_goal("Throw", "test", 0)


@pytest.mark.parametrize("options, message", [
    ({"task": "Throw"}, "unknown task 'Throw'"),
    ({"split": "val"}, "split must be one of"),
    ({"contexts": 0}, "contexts must be a positive integer, got 0"),
    ({"trials": 2.5}, "trials must be a positive integer, got 2.5"),
    ({"seed": -1}, "seed must be a non-negative integer, got -1"),
    ({"trial_timeout_s": 0}, "trial_timeout_s must be positive"),
])
def test_unit_spec_rejects_bad_values(tmp_path, options, message):
    with pytest.raises(ValueError, match=message):
        unit(tmp_path, MidRangeAgent, **options)


def test_budget_is_enforced_and_every_trial_recorded(tmp_path):
    path = run_unit(unit(tmp_path, MidRangeAgent, trials=3))
    data = results.read_json(path)
    assert data["header"]["trials"] == 3
    assert data["capabilities"] == {"chooses_tools": False, "trains": False}
    reference = list(gym.make("phyplan/Launch-v0").unwrapped.description.reference_construction)
    for index, context in enumerate(data["contexts"]):
        assert context["status"] == "ok" and context["index"] == index
        assert context["goal"] == context_goal("Launch", "test", index).tolist()
        trials = context["trials"]
        assert [t["trial"] for t in trials] == [1, 2, 3]  # never a 4th: the budget is the harness's
        rewards = [t["reward"] for t in trials]
        assert [t["regret"] for t in trials] == pytest.approx([1 - max(rewards[:k + 1]) for k in range(3)])
        for trial in trials:
            assert trial["tools"] == reference
            assert len(trial["outcome"]) == 2 and trial["act_s"] >= 0 and trial["observe_s"] >= 0
            assert trial["proxy_calls"] == 7 + 2
        assert context["reset_proxy_calls"] == 3


def test_a_context_plays_every_trial_after_a_success(tmp_path, monkeypatch):
    env = gym.make("phyplan/Launch-v0")
    description = env.unwrapped.description
    controls = ConstructionControls(description)
    env.reset(options={"goal": (2.0, 2.0)})  # out of the way: the ball flies freely
    _, _, _, _, info = env.step(controls.action(0.5 * (controls.low + controls.high)))
    landing = info["outcome"]
    monkeypatch.setattr(harness, "context_goal", lambda task, split, index, seed: landing.copy())
    data = results.read_json(run_unit(unit(tmp_path, MidRangeAgent, contexts=1)))
    context = data["contexts"][0]
    budget = data["header"]["trials"]
    assert len(context["trials"]) == budget and all(trial["success"] for trial in context["trials"])
    assert results.regret_curve(context, budget) == [context["trials"][0]["regret"]] * budget


def test_contexts_are_the_same_for_every_agent_and_run(tmp_path):
    first = results.read_json(run_unit(unit(tmp_path, SeedEcho)))
    other_agent = results.read_json(run_unit(unit(tmp_path, MidRangeAgent)))
    assert [c["goal"] for c in first["contexts"]] == [c["goal"] for c in other_agent["contexts"]]
    again = results.read_json(run_unit(unit(tmp_path, SeedEcho), force=True))
    assert trials_without_timing(first) == trials_without_timing(again)
    other_seed = results.read_json(run_unit(unit(tmp_path, SeedEcho, seed=1)))
    assert [c["goal"] for c in other_seed["contexts"]] == [c["goal"] for c in first["contexts"]]
    assert trials_without_timing(other_seed) != trials_without_timing(first)


def trials_without_timing(data):
    return [[{k: v for k, v in t.items() if not k.endswith("_s")} for t in c["trials"]] for c in data["contexts"]]


def test_fit_is_timed_and_its_real_trials_counted(tmp_path):
    data = results.read_json(run_unit(unit(tmp_path, FittingAgent, fit_budget=3)))
    (fit,) = data["fits"]
    assert fit["real_trials"] == 3 and fit["budget"] == 3 and fit["error"] is None and fit["wall_s"] > 0
    assert fit["cpu_s"] > 0  # its three trials ran in the agent's process
    assert all(c["status"] == "ok" for c in data["contexts"])


def test_fit_trials_in_a_subprocess_are_counted(tmp_path):
    (fit,) = results.read_json(run_unit(unit(tmp_path, SubprocessFittingAgent, fit_budget=5)))["fits"]
    assert fit["real_trials"] == 2


def test_fit_over_its_budget_fails_the_unit(tmp_path):
    data = results.read_json(run_unit(unit(tmp_path, GreedyFittingAgent, fit_budget=3)))
    assert "fit() ran 4 real trials, over its budget of 3" in data["fits"][0]["error"]
    assert [c["status"] for c in data["contexts"]] == ["failed", "failed"]
    assert "over its budget" in data["contexts"][1]["error"]
