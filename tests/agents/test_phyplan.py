"""PhyPlan and its ablations play real contexts within the budget; the MCTS Tool+Control baseline."""
import dataclasses
import functools

import gymnasium as gym
import numpy as np
import pytest
import torch

import phyplan_envs
from baselines.mcts_tool_control import MCTSToolControlAgent
from phyplan_agents import UnitSpec, get_agent, run_unit
from phyplan_agents.eval import results
from phyplan_agents.eval.agent_process import load_entry_point
from phyplan_agents.eval.protocol import check_action, check_agent
from phyplan_agents.phyplan.agent import ADDITIONS, PhyPlanAgent, PhyPlanConfig, PhyPlanConvMCTSAgent, \
    PhyPlanNoAdaptAgent
from phyplan_agents.phyplan.planning import MCTSConfig
from tests.support.phyplan_runs import play_one_context, tiny

torch.set_num_threads(1)

SEARCHES = ("control_search", "replan_search", "construction_search")
#: Every registered ablation of PhyPlan, and the settings in which it differs from ``phyplan``.
SINGLE_CHANGES = {
    "phyplan-noadapt": {("adapt",)},
    "phyplan-convmcts": {(search, "backup") for search in SEARCHES},
    "phyplan-no-keepbest": {("control_search", "keep_best"), ("replan_search", "keep_best")},
    "phyplan-no-refine": {("control_search", "refinements")},
    "phyplan-no-local-replan": {("replan_radius",)},
    "phyplan-one-completion": {("control_search", "completions"), ("replan_search", "completions")},
    "phyplan-ucb-decision": {(search, "decide_by") for search in SEARCHES},
}
VARIANTS = [*SINGLE_CHANGES, "phyplan-paper-mcts", "phyplan-authors"]


def _preset(name: str) -> PhyPlanConfig:
    return load_entry_point(get_agent(name).entry_point).preset


def _differences(config: PhyPlanConfig, reference: PhyPlanConfig) -> set[tuple[str, ...]]:
    """The settings (a field, or a search's field) in which ``config`` differs from ``reference``."""
    changed = set()
    for field in dataclasses.fields(PhyPlanConfig):
        mine, theirs = getattr(config, field.name), getattr(reference, field.name)
        if isinstance(mine, MCTSConfig):
            changed |= {(field.name, f.name) for f in dataclasses.fields(MCTSConfig)
                        if getattr(mine, f.name) != getattr(theirs, f.name)}
        elif mine != theirs:
            changed.add((field.name,))
    return changed


def _tiny(config: PhyPlanConfig) -> PhyPlanConfig:
    """``config`` with budgets small enough for a test; every switch of the variant is kept."""
    return tiny(config, gp_iterations=5)


def _play(agent, task: str, goal, trials: int = 5, rewards=None):
    """Play one context; ``rewards`` (optional) replaces the env's reward fed back to the agent, and
    then every trial is played (the env is reset to the same goal after a success)."""
    env = gym.make(phyplan_envs.ENV_ID_OF[task], max_trials=trials)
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


@pytest.mark.parametrize("name, paper_name", [("phyplan", "PhyPlan"), ("mcts-tool-control", "MCTS Tool+Control"),
                                              *((name, None) for name in VARIANTS)])
def test_agents_are_registered(name, paper_name):
    spec = get_agent(name)
    assert spec.paper_name == paper_name and spec.check_available() == (True, "")


@pytest.mark.parametrize("name", SINGLE_CHANGES)
def test_each_ablation_changes_only_its_own_settings(name):
    assert _differences(_preset(name), PhyPlanConfig()) == SINGLE_CHANGES[name]


def test_the_paper_row_runs_algorithm_1_as_written_and_the_authors_row_their_search():
    paper, authors = _preset("phyplan-paper-mcts"), _preset("phyplan-authors")
    assert paper == PhyPlanConfig().without(*ADDITIONS).with_searches(divisions=20, iterations=25)
    for search in SEARCHES:
        assert getattr(paper, search) == MCTSConfig.paper()  # one completion per pick, UCB decision
        assert getattr(authors, search) == MCTSConfig.authors_code()
    assert paper.replan_radius is None and authors.replan_radius is None
    unchanged = {("adapt",), ("gflownet",), ("top_k",), ("beta_sqrt",), ("gp_iterations",)}
    assert not (_differences(paper, PhyPlanConfig()) | _differences(authors, PhyPlanConfig())) & unchanged
    with pytest.raises(ValueError, match="keepbest"):
        PhyPlanConfig().without("keepbest")


@pytest.mark.parametrize("name", VARIANTS)
def test_each_ablation_plays_a_context_through_the_harness(name, tmp_path):
    agent_class = load_entry_point(get_agent(name).entry_point)
    context = play_one_context(name, functools.partial(agent_class, _tiny(agent_class.preset)), "Launch", tmp_path)
    assert 1 <= len(context["trials"]) <= 5 and context["reset_proxy_calls"] > 0
