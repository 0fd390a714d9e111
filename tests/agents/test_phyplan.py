"""PhyPlan and its ablations play real contexts within the budget; the MCTS Tool+Control baseline."""
import gymnasium as gym
import numpy as np
import pytest
import torch

import phyplan_envs  # noqa: F401  (registers the envs)
from baselines.mcts_tool_control import MCTSToolControlAgent
from phyplan_agents import UnitSpec, get_agent, run_unit
from phyplan_agents.eval import results
from phyplan_agents.phyplan.agent import PhyPlanAgent, PhyPlanConvMCTSAgent, PhyPlanNoAdaptAgent
from phyplan_agents.eval.protocol import check_action, check_agent

torch.set_num_threads(1)


def _play(agent, task: str, goal, trials: int = 5, rewards=None):
    """Play one context; ``rewards`` (optional) replaces the env's reward fed back to the agent, and
    then every trial is played (the env is reset to the same goal after a success)."""
    env = gym.make(f"phyplan/{task}-v0", max_trials=trials)
    obs, _ = env.reset(options={"goal": np.asarray(goal)})
    agent.reset(env.unwrapped.description, obs, seed=0)
    actions = []
    for trial in range(trials):
        action = agent.act(obs)
        check_action(env.unwrapped.description, check_agent(agent), action)
        obs, reward, terminated, truncated, info = env.step(action)
        actions.append(action)
        agent.observe(action, reward if rewards is None else rewards[trial], info["outcome"], obs)
        if terminated and rewards is not None:
            env.reset(options={"goal": np.asarray(goal)})
        elif terminated or truncated:
            break
    return actions


def test_phyplan_plays_a_context_through_the_harness_within_the_budget(tmp_path):
    unit = UnitSpec(agent="phyplan", entry_point=get_agent("phyplan").entry_point, task="Slide", contexts=1,
                    results_root=str(tmp_path))
    data = results.read_json(run_unit(unit))
    context = data["contexts"][0]
    assert context["status"] == "ok", context["error"]
    assert data["capabilities"]["chooses_tools"]
    assert 1 <= len(context["trials"]) <= 5
    assert context["reset_proxy_calls"] > 0  # the GFlowNet's construction searches and the candidates' plans
    for trial in context["trials"]:
        assert trial["event"] != "invalid" and trial["invalid"] is None


def test_trials_go_to_the_gflownet_candidates_and_feed_their_gps():
    agent = PhyPlanAgent()
    actions = _play(agent, "Launch", goal=(-0.3, -0.35), trials=3,
                    rewards=[0.5, 0.4, 0.3])  # never a success, so all three trials are played
    assert len(agent.candidates) == 3 and len(set(agent.candidates)) == 3
    top, _ = agent.gflownet.top_k(3)
    assert agent.candidates == [tuple(c) for c in top.tolist()]
    played = [tuple(a["tools"].tolist()) for a in actions]
    assert set(played) <= set(agent.candidates)
    assert sum(agent.correction.trials(c) for c in agent.candidates) == 3
    assert agent.proxy_calls > 0


def test_a_disappointing_trial_hands_the_next_one_to_another_candidate():
    agent = PhyPlanAgent()
    first, second = _play(agent, "Launch", goal=(-0.3, -0.35), trials=2, rewards=[-5.0, 0.0])
    assert tuple(first["tools"]) != tuple(second["tools"])  # its GP now predicts a large shortfall


def test_noadapt_never_fits_a_gp_and_convmcts_backs_up_means():
    agent = PhyPlanNoAdaptAgent()
    _play(agent, "Launch", goal=(-0.3, -0.35), trials=2, rewards=[0.5, 0.4])
    assert all(agent.correction.trials(c) == 0 for c in agent.candidates)
    conventional = PhyPlanConvMCTSAgent().config
    assert {conventional.control_search.backup, conventional.replan_search.backup,
            conventional.construction_search.backup} == {"mean"}


def test_mcts_tool_control_expands_twice_and_plays_its_best_construction():
    agent = MCTSToolControlAgent()
    actions = _play(agent, "Slide", goal=(-0.5, -0.6), trials=2, rewards=[0.5, 0.4])
    # Two expansions: the 19 slot options (each with a random table friction), then the 6 frictions of the best.
    assert 19 <= len(agent.construction_rewards) <= 19 + 6
    best = max(agent.construction_rewards, key=agent.construction_rewards.get)
    assert agent.candidates == [best]
    assert all(tuple(a["tools"].tolist()) == best for a in actions)


@pytest.mark.parametrize("name, paper_name", [("phyplan", "PhyPlan"), ("phyplan-noadapt", None),
                                              ("phyplan-convmcts", None), ("mcts-tool-control", "MCTS Tool+Control")])
def test_agents_are_registered(name, paper_name):
    spec = get_agent(name)
    assert spec.paper_name == paper_name and spec.check_available() == (True, "")
