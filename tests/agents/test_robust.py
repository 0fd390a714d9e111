"""Robust planning (scores under the declared execution error) and the repaired reward GP: the scorer,
the scatter-aware correction, and the registered variants."""
import dataclasses
import functools
import math

import gymnasium as gym
import numpy as np
import pytest
import torch

import phyplan_envs
from phyplan_agents import get_agent
from phyplan_agents.common.checks import ConfigValueError
from phyplan_agents.common.gp_ucb import ResidualPrior, RewardCorrection, ScatterAwareCorrection
from phyplan_agents.eval.agent_process import load_entry_point
from phyplan_agents.eval.configuration import agent_config, configuration_hash
from phyplan_agents.phyplan.agent import PhyPlanAgent, PhyPlanConfig, PhyPlanRobustAgent, PhyPlanRobustFullAgent, \
    RobustPhyPlanConfig, RobustScatterAwarePhyPlanConfig, ScatterAwarePhyPlanConfig
from phyplan_agents.phyplan.latent_adaptation import LatentAdaptConfig, RobustLatentAdaptConfig
from phyplan_agents.phyplan.planning.robust import ControlScorer, ExecutionScatter, RobustScoring
from phyplan_agents.phyplan.proxy import make_proxy
from tests.support.phyplan_runs import play_one_context, tiny

torch.set_num_threads(1)

NEW_AGENTS = {"phyplan-robust": RobustPhyPlanConfig, "phyplan-noadapt-robust": RobustPhyPlanConfig,
              "phyplan-robustgp": None,
              "phyplan-robust-robustgp": RobustScatterAwarePhyPlanConfig,
              "phyplan-latentadapt-robust": RobustLatentAdaptConfig,
              "phyplan-materialadapt-robust": RobustLatentAdaptConfig}


def _description(task: str, setting: str):
    env = gym.make(phyplan_envs.ENV_ID_OF[task], setting=setting)
    description = env.unwrapped.description
    env.close()
    return description


@pytest.fixture(scope="module")
def bridge_realistic():
    return _description("Bridge", "realistic")


@pytest.fixture(scope="module")
def bridge_ideal():
    return _description("Bridge", "ideal")


class CliffProxy:
    """A toy proxy on one control: the reward climbs to 1 at ``edge`` and drops to -1 just past it."""

    def __init__(self, index: int, edge: float):
        self.index, self.edge, self.calls, self.rows = index, edge, 0, 0

    def rewards(self, tools, controls, goal):
        self.calls += 1
        self.rows += len(controls)
        x = np.asarray(controls, dtype=float)[:, self.index]
        return np.where(x <= self.edge, 1.0 - 5.0 * (self.edge - x), -1.0)


def _candidates(description, index: int, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    controls = np.tile(description.layout.midpoint, (len(values), 1))
    controls[:, index] = values
    return np.zeros((len(values), len(description.slots)), dtype=int), controls


def test_where_no_error_is_declared_scores_are_the_proxy_rewards_and_nothing_is_drawn(bridge_ideal):
    proxy = make_proxy(bridge_ideal)
    rng = np.random.default_rng(7)
    state = rng.bit_generator.state
    scorer = ControlScorer(bridge_ideal, RobustScoring(perturbations=8), rng)
    assert not scorer.robust and rng.bit_generator.state == state
    layout = bridge_ideal.layout
    controls = layout.low + np.random.default_rng(0).random((64, len(layout.low))) * (layout.high - layout.low)
    tools = np.tile([12, 15], (64, 1))
    goal = np.array([-0.3, -0.6])
    np.testing.assert_array_equal(scorer.scores(proxy, tools, controls, goal), proxy.rewards(tools, controls, goal))
    mean, sd = scorer.spread(proxy, tools, controls, goal)
    np.testing.assert_array_equal(mean, proxy.rewards(tools, controls, goal))
    assert not sd.any()


def test_the_robust_pick_leaves_the_knife_edge_the_nominal_pick_sits_on(bridge_realistic):
    index = bridge_realistic.layout.index("slot1_pendulum_plane")
    sd = ExecutionScatter(bridge_realistic).sd[index]
    assert sd == pytest.approx(math.radians(math.hypot(0.75, 1.5)))  # calibration and repeatability, both noise
    edge = -0.8
    proxy = CliffProxy(index, edge)
    tools, controls = _candidates(bridge_realistic, index, edge - sd * np.array([0.0, 0.5, 1.0, 2.0, 3.0, 5.0]))
    goal = np.zeros(2)
    scorer = ControlScorer(bridge_realistic, RobustScoring(perturbations=16), np.random.default_rng(0))
    nominal = scorer.scores(proxy, tools, controls, goal, robust=False)
    robust = scorer.scores(proxy, tools, controls, goal)
    assert np.argmax(nominal) == 0  # right on the edge
    assert np.argmax(robust) > 0  # back from the edge
    assert robust[0] < 0.5 < robust[np.argmax(robust)]
    # One proxy call for the N x K perturbed rows (plus the nominal call above).
    assert proxy.calls == 2 and proxy.rows == len(tools) * (1 + 16)
    cautious = ControlScorer(bridge_realistic, RobustScoring(perturbations=16, sd_weight=1.0), np.random.default_rng(0))
    assert np.all(cautious.scores(proxy, tools, controls, goal) <= robust)


def test_robust_scores_reproduce_from_the_seed_and_leave_the_agent_stream_alone(bridge_realistic):
    proxy = make_proxy(bridge_realistic)
    layout = bridge_realistic.layout
    controls = layout.low + np.random.default_rng(1).random((32, len(layout.low))) * (layout.high - layout.low)
    tools = np.tile([12, 15], (32, 1))
    goal = np.array([-0.3, -0.6])

    def scores(seed):
        rng = np.random.default_rng(seed)
        scorer = ControlScorer(bridge_realistic, RobustScoring(perturbations=8), rng)
        return scorer.scores(proxy, tools, controls, goal), rng.random()

    (first, after), (again, after_again), (other, _) = scores(3), scores(3), scores(4)
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)
    assert after == after_again == np.random.default_rng(3).random()  # the agent's own draws are unchanged
    # The same perturbations serve every call: a candidate scores the same alone and in a batch.
    scorer = ControlScorer(bridge_realistic, RobustScoring(perturbations=8), np.random.default_rng(3))
    assert scorer.scores(proxy, tools[5:6], controls[5:6], goal)[0] == pytest.approx(first[5], abs=1e-12)


def test_perturbed_yaws_wrap_and_a_slot_angle_errs_by_a_tangential_distance(bridge_realistic):
    layout = bridge_realistic.layout
    scatter = ExecutionScatter(bridge_realistic)
    yaw = layout.index("slot2_bridge_yaw")
    controls = layout.midpoint[None].copy()
    controls[0, yaw] = math.pi - 1e-3
    executed = scatter.perturbed(controls, np.random.default_rng(0).standard_normal((64, len(layout.low))))
    assert np.all((executed[0, :, yaw] >= -math.pi) & (executed[0, :, yaw] <= math.pi))
    assert (executed[0, :, yaw] < 0).any()  # some wrapped past pi
    # Bridge's gap slot lies at a constant 0.375 m (its placement): the declared m become radians there.
    declared = bridge_realistic.tolerances.controls[layout.index("slot2_angle")]
    assert scatter.sd[layout.index("slot2_angle")] == pytest.approx(
        math.hypot(declared.calibration_sd, declared.repeatability_sd) / 0.375)
    ricochet = _description("Ricochet", "realistic")
    angle, radius = ricochet.layout.index("slot2_angle"), ricochet.layout.index("slot2_radius")
    at = np.tile(ricochet.layout.midpoint, (2, 1))
    at[:, radius] = [0.25, 0.5]
    noise = np.zeros((1, len(ricochet.layout.low)))
    noise[0, angle] = 1.0
    moved = ExecutionScatter(ricochet).perturbed(at, noise)[:, 0, angle] - at[:, angle]
    assert moved[0] == pytest.approx(2 * moved[1])  # a tangential position error: radians fall with distance


@pytest.mark.parametrize("change, message", [
    (dict(perturbations=1), "at least 2"), (dict(perturbations=0), "perturbations"),
    (dict(perturbations=2.5), "perturbations"), (dict(sd_weight=-1.0), "sd_weight"),
    (dict(sd_weight=math.nan), "sd_weight")])
def test_bad_robust_settings_are_refused_by_name(change, message):
    with pytest.raises(ValueError, match=message):
        RobustScoring(**change)


def test_a_bad_scatter_k_is_refused_by_name():
    with pytest.raises(ValueError, match="scatter_perturbations"):
        ScatterAwarePhyPlanConfig(scatter_perturbations=1)


def test_a_single_noisy_failure_no_longer_demotes_a_construction_its_scatter_explains():
    construction, tried, far = (12, 15), np.array([[0.5, 0.5, 0.5]]), np.array([[0.2, 0.8, 0.4]])
    paper = RewardCorrection(iterations=40)
    paper.add(construction, tried[0], real_reward=0.0, proxy_reward=0.9)
    knife_edge = ScatterAwareCorrection()
    knife_edge.add(construction, tried[0], real_reward=0.0, proxy_reward=0.9, scatter=0.45)
    firm = ScatterAwareCorrection()
    firm.add(construction, tried[0], real_reward=0.0, proxy_reward=0.9, scatter=0.0)
    for at in (tried, far):
        assert paper.ucb_terms(construction, at)[0] < -0.6  # the paper's GP: the whole miss, everywhere
        assert knife_edge.ucb_terms(construction, at)[0] > -0.25  # mostly the execution's scatter
    assert firm.ucb_terms(construction, tried)[0] < -0.7  # the proxy was sure: the miss is evidence
    assert knife_edge.trials(construction) == 1 and paper.ucb_terms((1, 2), tried)[0] == 0.0
    # An untried construction inherits part of the context's shift: more of a firm miss than of a noisy one.
    assert firm.ucb_terms((1, 2), tried)[0] < knife_edge.ucb_terms((1, 2), tried)[0] < 0.0
    assert ScatterAwareCorrection().ucb_terms((1, 2), tried)[0] == 0.0  # nothing before the first trial
    no_controls = ScatterAwareCorrection()  # a construction without controls: one point, its trials averaged
    for real in (0.2, 0.4):
        no_controls.add((0,), np.zeros(0), real_reward=real, proxy_reward=0.5, scatter=0.0)
    assert -0.2 < no_controls.ucb_terms((0,), np.zeros((3, 0)))[0] < 0.0
    with pytest.raises(ValueError, match="scatter"):
        firm.add(construction, tried[0], 0.0, 0.9, scatter=math.nan)
    with pytest.raises(ConfigValueError, match="lengthscale"):
        ResidualPrior(lengthscale=0.0)


@pytest.mark.parametrize("name", NEW_AGENTS)
def test_the_new_variants_are_registered_with_their_settings_in_the_hash(name):
    spec = get_agent(name)
    assert spec.check_available() == (True, "") and spec.ablation  # rows of the robustness study
    agent_class = load_entry_point(spec.entry_point)
    config = agent_config(agent_class())
    assert config is not None
    assert ("robustness" in config) == (NEW_AGENTS[name] is not None)
    if name.endswith("robustgp"):
        assert "residuals" in config and "scatter_perturbations" in config
    latent_based = name.startswith(("phyplan-latentadapt", "phyplan-materialadapt"))
    base = load_entry_point(get_agent("phyplan-latentadapt").entry_point) if latent_based else PhyPlanAgent
    if "noadapt" in name:
        assert not agent_class().config.adapt
    assert configuration_hash(spec.entry_point, config, 0) != configuration_hash(
        spec.entry_point, agent_config(base()), 0)


def test_the_existing_agents_keep_their_configs():
    assert not any(f.name in ("robustness", "residuals") for f in dataclasses.fields(PhyPlanConfig))
    assert not any(f.name == "robustness" for f in dataclasses.fields(LatentAdaptConfig))
    assert PhyPlanConfig().plan_scoring is None and PhyPlanConfig().scatter_scoring is None
    assert type(PhyPlanConfig().reward_correction()) is RewardCorrection


def _tiny(config):
    return tiny(config, gp_iterations=5)


def _actions(agent, setting: str, trials: int = 3):
    env = gym.make("phyplan/Launch-v0", max_trials=trials, setting=setting, terminate_on_success=False)
    obs, _ = env.reset(seed=5)
    agent.reset(env.unwrapped.description, obs, seed=0)
    played = []
    for _ in range(trials):
        action = agent.act(obs)
        obs, reward, _, _, info = env.step(action)
        agent.observe(action, reward, info["outcome"], obs)
        played.append((tuple(action["tools"].tolist()), np.asarray(action["controls"]).tolist()))
    env.close()
    return played


def test_in_the_ideal_setting_robust_planning_is_phyplan_exactly():
    assert _actions(PhyPlanRobustAgent(_tiny(RobustPhyPlanConfig())), "ideal") == \
        _actions(PhyPlanAgent(_tiny(PhyPlanConfig())), "ideal")


def test_robust_plans_with_the_repaired_gp_play_a_realistic_context_in_the_harness(tmp_path):
    context = play_one_context("phyplan-robust-robustgp",
                               functools.partial(PhyPlanRobustFullAgent, _tiny(RobustScatterAwarePhyPlanConfig())),
                               "Launch", tmp_path, trials=3, setting="realistic")
    assert len(context["trials"]) == 3
