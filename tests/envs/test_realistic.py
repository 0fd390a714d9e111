"""The realistic setting (actuation noise, per-context physics, all trials played) and the ideal one.

The ideal setting must be the behaviour from before the realistic one existed, bit for bit; the
realistic one must be deterministic per context seed, hide its true values from the agent and draw
with the documented spreads (phyplan_envs.realism, docs/realistic.md).
"""
import math
import pickle
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from phyplan_envs import catalog, contacts, realism
from phyplan_envs.catalog import ToolKind
from phyplan_envs.control_layout import TOOL_CONTROLS, Control, ControlLayout, compose_controls
from phyplan_envs.description import ExecutionTolerance, describe
from phyplan_envs.env import PhyPlanEnv
from phyplan_envs.physics import TrialSimulator
from phyplan_envs.realism import Actuation, ContextSeeds, RealismConfig, draw_physics, nominal_physics, resolve_setting
from phyplan_envs.scene import build_scene
from phyplan_envs.seeding import env_context_root
from phyplan_envs.tasks import TASKS
from phyplan_envs._version import MUJOCO_VERSION
from tests.support.actions import reference_action
from tests.support.mujoco_version import recorded_with

# Recorded at the commit before the realistic setting (f72fe1f): reset(seed=11), then the reference
# construction with controls drawn by default_rng(3) (uniform in bounds), three trials. Goal (x, y),
# then per trial (reward, outcome x, outcome y, event), as float.hex (outcomes asserted bit for bit). Launch, Slide and Bridge only:
# Bounce's and Ricochet's physics are still being revised (their own issues), these three are settled.
# They hold bit for bit on the pinned MuJoCo release, which they were checked against.
RECORDED_IDEAL_MUJOCO = MUJOCO_VERSION
RECORDED_IDEAL = {
    "Launch": (("-0x1.718b81364e458p-4", "-0x1.c3379efbcd454p-2"),
               ("-0x1.268dcbd4a9804p-1", "-0x1.926bda00ede24p-1", "-0x1.3a01266a913c9p-2", "floor"),
               ("0x1.0d6780d58d830p-3", "-0x1.e8719085d37e8p-2", "-0x1.8b419008f7347p-2", "floor"),
               ("-0x1.de9f4c3d15780p-3", "-0x1.0c4630063ea38p-1", "-0x1.8352ad344e620p-4", "floor")),
    "Slide": (("-0x1.a4bb7098ef9d5p-3", "-0x1.00dbd0739ac79p+0"),
              ("-0x1.38d5c6e4bf65ep-1", "-0x1.d42aca6c470b6p+0", "-0x1.6aa2d29cdf893p-1", "floor"),
              ("0x1.65d2a694b04e2p-2", "-0x1.732f7da8b507cp-1", "-0x1.2c21d37f53f23p-1", "rest"),
              ("0x1.27bb959e303a0p-6", "-0x1.64ca1d76fd32bp-1", "-0x1.01ddb29698e2bp-3", "rest")),
    "Bridge": (("-0x1.9a98794a770cbp-3", "-0x1.f5572796dbc6fp-1"),
               ("0x1.69d41d5e795acp-3", "-0x1.f1276ada8a8edp-3", "-0x1.42445b1245edfp-3", "floor"),
               ("-0x1.58f8408e55820p-5", "-0x1.b7ee083b3b94ep-2", "0x1.2e2f53b87da03p-5", "floor"),
               ("0x1.3a8ac7179d710p-4", "-0x1.ee96d81f54ddap-4", "-0x1.eaa143545146ep-5", "rest")),
}
IDEAL_SPELLINGS = {
    "default": {},
    "setting": {"setting": "ideal"},
    "every_part_off": {"setting": "realistic", "perception": "exact", "actuation_noise": 0, "physics_variation": 0.0},
}


def _layout(scene):
    return describe(scene.task, scene.fixtures).layout


def _random_controls(env, rng):
    space = env.action_space["controls"]
    return rng.uniform(space.low.astype(float), space.high.astype(float))


def _recorded_trials(task: str, spelling: str):
    """Replay the recorded context of ``task``: yields (recorded row, what the env returned now)."""
    env = PhyPlanEnv(task, **IDEAL_SPELLINGS[spelling])
    assert env.realism.ideal
    goal, *trials = RECORDED_IDEAL[task]
    obs, info = env.reset(seed=11)
    assert tuple(float(g).hex() for g in info["goal"]) == goal  # goals come from numpy alone
    np.testing.assert_array_equal(obs["goal"], info["goal"].astype(np.float32))
    rng = np.random.default_rng(3)
    for row in trials:
        controls = _random_controls(env, rng)
        obs, reward, terminated, truncated, info = env.step(reference_action(env, controls))
        np.testing.assert_array_equal(info["executed_controls"], info["commanded_controls"])
        np.testing.assert_array_equal(info["placement_offsets"], 0.0)
        assert not terminated and not truncated
        yield row, reward, info


@recorded_with(RECORDED_IDEAL_MUJOCO)
@pytest.mark.parametrize("spelling", IDEAL_SPELLINGS)
@pytest.mark.parametrize("task", sorted(RECORDED_IDEAL))
def test_ideal_setting_reproduces_the_recorded_trials_bit_for_bit(task, spelling):
    for (reward_hex, x_hex, y_hex, event), reward, info in _recorded_trials(task, spelling):
        assert (info["outcome"][0].hex(), info["outcome"][1].hex(), info["event"]) == (x_hex, y_hex, event)
        # The reward formula's code has been rewritten since (same law, rounding may differ by an ulp).
        assert reward == pytest.approx(float.fromhex(reward_hex), rel=1e-12, abs=1e-15)


#: How far a recorded outcome may move on another MuJoCo release, by how the trial ended. Measured on
#: 4.2.0 against these 4.1.0 records: a puck at rest moved 2.3 mm at most (after 1.96 m of sliding),
#: and a puck that tumbled off the bridge's edge 3.2 cm (docs/tasks.md, "MuJoCo versions").
#: A fall may move by up to half the goal square, so a score changes by less than one goal's width.
OTHER_RELEASE_REST_TOLERANCE = 0.005  # m


@pytest.mark.parametrize("task", sorted(RECORDED_IDEAL))
def test_ideal_setting_reproduces_the_recorded_trials_within_tolerance_on_any_release(task):
    half_size = TASKS[task]().goal.half_size
    for (reward_hex, x_hex, y_hex, event), reward, info in _recorded_trials(task, "default"):
        recorded = np.array([float.fromhex(x_hex), float.fromhex(y_hex)])
        tolerance = OTHER_RELEASE_REST_TOLERANCE if event == "rest" else half_size
        assert info["event"] == event
        assert np.linalg.norm(info["outcome"] - recorded) <= tolerance, (info["outcome"], recorded)


@pytest.mark.parametrize("task", ["Bounce", "Ricochet"])
def test_ideal_trials_are_the_bare_simulators(task):
    """Tasks without recorded numbers: the ideal env adds nothing to a nominal trial."""
    env = PhyPlanEnv(task, setting="ideal")
    env.reset(seed=11)
    scene = build_scene(TASKS[task]())
    simulator = TrialSimulator(scene, _layout(scene))
    rng = np.random.default_rng(3)
    for _ in range(2):
        controls = _random_controls(env, rng)
        info = env.step(reference_action(env, controls))[4]
        bounds = np.array([(c.low, c.high) for c in env.task.controls])
        simulator.set_up(env.goal, env.task.reference_construction, (), np.clip(controls, *bounds.T))
        np.testing.assert_array_equal(simulator.run().trajectory.position, info["trajectory"].position)
        assert info["object_params"] == {"mass": env.task.object.mass, "friction": env.task.object.material.friction,
                                         "restitution": env.task.object.material.restitution}


def _realistic(task, **kwargs):
    return PhyPlanEnv(task, setting="realistic", terminate_on_success=False, **kwargs)


@pytest.mark.parametrize("task", sorted(TASKS))
def test_same_seed_and_actions_are_bit_identical_under_noise(task):
    first, second = _realistic(task), _realistic(task)
    rng = np.random.default_rng(0)
    actions = [reference_action(first, _random_controls(first, rng)) for _ in range(2)]
    for env in (first, second):
        env.reset(seed=4)
    for action in actions:
        a, b = first.step(action), second.step(action)
        assert a[1] == b[1]
        np.testing.assert_array_equal(a[4]["executed_controls"], b[4]["executed_controls"])
        np.testing.assert_array_equal(a[4]["trajectory"].position, b[4]["trajectory"].position)
        assert a[4]["tool_params"] == b[4]["tool_params"]
    # A later unseeded context is the next one of the same sequence in both envs.
    assert first.reset()[1]["goal"].tolist() == second.reset()[1]["goal"].tolist()
    assert first.step(actions[0])[1] == second.step(actions[0])[1]


def test_trial_noise_and_physics_do_not_depend_on_earlier_actions():
    """The k-th trial's error is the context's, whatever the agent tried before (per-trial streams)."""
    first, second = _realistic("Ricochet"), _realistic("Ricochet")
    first.reset(seed=9)
    second.reset(seed=9)
    rng = np.random.default_rng(1)
    first.step(reference_action(first, _random_controls(first, rng)))
    second.step({"tools": np.array([7, 2]), "controls": _random_controls(second, rng)})
    action = reference_action(first)
    a, b = first.step(action)[4], second.step(action)[4]
    np.testing.assert_array_equal(a["executed_controls"], b["executed_controls"])
    np.testing.assert_array_equal(a["placement_offsets"], b["placement_offsets"])
    assert a["outcome"].tolist() == b["outcome"].tolist()


def test_contexts_differ_across_seeds_tasks_and_trials_and_goals_match_the_ideal_setting():
    def executed(task, seed):
        env = _realistic(task)
        goal = env.reset(seed=seed)[1]["goal"]  # the true goal (the observation's is the camera's)
        info = env.step(reference_action(env))[4]
        return goal, info["executed_controls"][:4], info["object_params"]

    goal, controls, physics = executed("Launch", 1)
    other_goal, other_controls, other_physics = executed("Launch", 2)
    assert not np.array_equal(controls, other_controls) and physics != other_physics
    assert not np.array_equal(controls, executed("Slide", 1)[1][:4])  # same seed, another task
    ideal = PhyPlanEnv("Launch")
    np.testing.assert_array_equal(ideal.reset(seed=1)[1]["goal"], goal)  # the draws leave np_random alone


def test_true_values_stay_out_of_the_observation_and_the_description():
    """Physics and execution: the camera's estimates of the goal and start are tested with it."""
    ideal, real = PhyPlanEnv("Bridge"), _realistic("Bridge")
    obs, _ = real.reset(seed=0)
    assert set(obs) == set(ideal.observation_space.spaces)
    obs, _, _, _, info = real.step(reference_action(real))
    np.testing.assert_array_equal(obs["last_outcome"], info["outcome"].astype(np.float32))
    assert not np.array_equal(info["executed_controls"], info["commanded_controls"])
    bridge = info["tool_params"][1]
    assert bridge["friction"] != catalog.tool_variant(bridge["option"]).material.friction  # info: the truth
    assert info["object_params"]["friction"] != real.task.object.material.friction
    described, nominal = real.description, ideal.description  # the description and catalog: nominal
    assert described.tool_catalog == catalog.TOOL_CATALOG
    assert (described.object.material, described.object.mass) == (nominal.object.material, nominal.object.mass)
    assert [f.material for f in described.fixtures] == [f.material for f in nominal.fixtures]
    assert described.material_choices == nominal.material_choices


def test_each_part_can_be_turned_on_alone():
    assert resolve_setting("realistic") == RealismConfig("camera", 1.0, 1.0)
    noise_only = _realistic("Launch", perception="exact", physics_variation=0)
    noise_only.reset(seed=0)
    info = noise_only.step(reference_action(noise_only))[4]
    assert not np.array_equal(info["executed_controls"], info["commanded_controls"])
    assert info["tool_params"][0]["restitution"] == catalog.tool_variant(12).material.restitution
    physics_only = _realistic("Launch", perception="exact", actuation_noise=0)
    physics_only.reset(seed=0)
    info = physics_only.step(reference_action(physics_only))[4]
    np.testing.assert_array_equal(info["executed_controls"], info["commanded_controls"])
    assert info["tool_params"][0]["restitution"] != catalog.tool_variant(12).material.restitution


def test_the_model_carries_the_true_pair_parameters():
    env = _realistic("Slide")
    env.reset(seed=2)
    info = env.step({"tools": np.array([12, 3]), "controls": env.description.layout.midpoint.copy()})[4]
    model, scene = env._scene.model, env._scene
    assert all(model.pair(f"pair_{i}").id == i for i in range(model.npair))
    pendulum = info["tool_params"][0]
    pair_id = scene.pair_sources.index("pendulum_12")
    assert model.pair_friction[pair_id, 0] == pendulum["pair_friction"]
    np.testing.assert_array_equal(model.pair_solref[pair_id],
                                  contacts.solref_for_restitution(pendulum["pair_restitution"]))
    table_pair = scene.material_choice_pairs[0][0]
    assert model.pair_friction[table_pair, 0] == pytest.approx(
        0.5 * (info["object_params"]["friction"] + info["material_params"]["table_friction"]))
    hinge_dof = scene.tools[0][12].hinge_dof
    arm = model.dof_bodyid[hinge_dof]
    assert model.body_mass[arm] == pytest.approx(pendulum["bob_mass"] + 1e-4, rel=1e-6)


def test_physics_draws_lie_in_the_documented_ranges():
    scene = build_scene(TASKS["Ricochet"]())
    nominal = nominal_physics(scene)
    ratios, shifts, masses = [], [], []
    for seed in range(200):
        drawn = draw_physics(scene, ContextSeeds(env_context_root(seed, "Ricochet")).physics(), 1.0)
        for name, material in drawn.surfaces.items():
            base = nominal.surfaces[name]
            if base.friction > 0:
                ratios.append(material.friction / base.friction)
            assert 0.0 <= material.restitution <= 1.0
            if 0.0 < material.restitution < 1.0:
                shifts.append(material.restitution - base.restitution)
        masses += [drawn.bob_masses[o] / m for o, m in nominal.bob_masses.items()]
        for surface in drawn.surfaces.values():
            low, high = contacts.RESTITUTION_RANGE
            assert low <= drawn.pair(surface)[1] <= high
    for values, half_width, centre in ((ratios, realism.FRICTION_SPREAD, 1.0),
                                       (shifts, realism.RESTITUTION_SPREAD, 0.0),
                                       (masses, realism.BOB_MASS_SPREAD, 1.0)):
        values = np.array(values)
        assert np.all(np.abs(values - centre) <= half_width + 1e-12)
        assert np.ptp(values) > 1.8 * half_width  # uniform over the whole range, not a narrow part
        assert np.std(values) == pytest.approx(half_width / math.sqrt(3), rel=0.1)
    halved = draw_physics(scene, ContextSeeds(env_context_root(0, "Ricochet")).physics(), 0.5)
    full = draw_physics(scene, ContextSeeds(env_context_root(0, "Ricochet")).physics(), 1.0)
    assert halved.bob_masses[7] - 2.0 == pytest.approx(0.5 * (full.bob_masses[7] - 2.0))


@pytest.mark.parametrize("task", ["Ricochet", "Bounce"])
def test_actuation_error_has_the_documented_spreads(task):
    scene = build_scene(TASKS[task]())
    controls = scene.task.controls
    commanded = _layout(scene).midpoint.copy()
    contexts, trials = 300, 40
    errors, placements = [], []
    for seed in range(contexts):
        actuation = Actuation(scene, _layout(scene), ContextSeeds(env_context_root(seed, task)), 1.0)
        runs = [actuation.execute(commanded, k) for k in range(trials)]
        errors.append([executed - commanded for executed, _ in runs])
        placements.append([offsets for _, offsets in runs])
    errors, placements = np.array(errors), np.array(placements)  # (context, trial, control), (..., slot, xy)
    radius = np.ones(len(controls))
    for index, control in enumerate(controls):
        if control.name.endswith("angle"):  # slot 2's angle: a tangential position error at its distance
            extras = dict(zip((c.name for c in scene.task.extra_controls), commanded[-len(scene.task.extra_controls):]))
            radius[index] = np.linalg.norm(scene.task.slot_anchor(1, extras)[:2])
    errors = errors * radius
    for index, control in enumerate(controls):
        spread = realism.control_error(_layout(scene), index)
        within = errors[:, :, index].std(axis=1, ddof=1)
        assert np.sqrt(np.mean(within ** 2)) == pytest.approx(spread.per_trial, rel=0.05), control.name
        offsets = errors[:, :, index].mean(axis=1)
        expected = math.sqrt(spread.systematic ** 2 + spread.per_trial ** 2 / trials)
        assert offsets.std(ddof=1) == pytest.approx(expected, rel=0.12), control.name
    fixed = [i for i in range(len(scene.task.slots)) if not scene.task.placement_at(i, np.ones(2))]
    moved = [i for i in range(len(scene.task.slots)) if i not in fixed]
    assert np.all(placements[:, :, moved] == 0.0)
    xy = placements[:, :, fixed]
    assert np.sqrt(np.mean(xy.std(axis=1, ddof=1) ** 2)) == pytest.approx(realism.POSITION_ERROR.per_trial, rel=0.05)
    assert xy.mean(axis=1).std(ddof=1) == pytest.approx(math.hypot(
        realism.POSITION_ERROR.systematic, realism.POSITION_ERROR.per_trial / math.sqrt(trials)), rel=0.12)
    doubled = Actuation(scene, _layout(scene), ContextSeeds(env_context_root(0, task)), 2.0).execute(commanded, 0)[0]
    np.testing.assert_allclose(doubled - commanded, 2 * errors[0, 0] / radius, rtol=1e-9, atol=1e-15)


def test_execution_errors_come_from_the_layout():
    assert set(realism.TOOL_CONTROL_ERRORS) == {tool.name for tool in TOOL_CONTROLS}
    layout = ControlLayout(compose_controls(["slot1"], (Control("spin", "rad/s", 0.0, 1.0, "a spin rate"),)),
                           1, (ToolKind.EMPTY,))
    assert [realism.control_error(layout, i) for i in range(4)] == [
        realism.YAW_ERROR, realism.YAW_ERROR, realism.RELEASE_ERROR, realism.YAW_ERROR]
    with pytest.raises(ValueError, match="extra control 'spin' in 'rad/s' has no actuation error model"):
        realism.control_error(layout, 4)


def test_executed_controls_stay_in_bounds_and_full_turn_yaws_wrap():
    scene = build_scene(TASKS["Ricochet"]())
    low = np.array([c.low for c in scene.task.controls])
    high = np.array([c.high for c in scene.task.controls])
    actuation = Actuation(scene, _layout(scene), ContextSeeds(env_context_root(0, "Ricochet")), 50.0)
    for trial in range(20):
        executed, _ = actuation.execute(high.copy(), trial)
        assert np.all((executed >= low) & (executed <= high))
    wedge_yaw = [c.name for c in scene.task.controls].index("slot2_wedge_yaw")
    assert len({round(actuation.execute(high.copy(), k)[0][wedge_yaw], 6) for k in range(20)}) > 10


def test_env_reports_the_actuation_it_executed():
    env = _realistic("Bounce")
    env.reset(seed=6)
    commanded = env.description.layout.midpoint.copy()
    info = env.step(reference_action(env, commanded))[4]
    expected_controls, expected_offsets = Actuation(env._scene, env.description.layout, env._context, 1.0).execute(commanded, 0)
    np.testing.assert_array_equal(info["executed_controls"], expected_controls)
    np.testing.assert_array_equal(info["placement_offsets"], expected_offsets)
    np.testing.assert_array_equal(info["commanded_controls"], commanded)
    np.testing.assert_allclose(info["trajectory"].position[0], [0, 0, expected_controls[-1]])  # the drop height


def test_all_trials_are_played_without_terminate_on_success():
    probe = PhyPlanEnv("Launch")
    probe.reset(seed=0)
    action = reference_action(probe)
    landing = probe.step(action)[4]["outcome"]
    env = PhyPlanEnv("Launch", terminate_on_success=False)
    env.reset(options={"goal": landing})
    for trial in range(1, env.max_trials + 1):
        _, reward, terminated, truncated, info = env.step(action)
        assert info["success"] and info["first_success_trial"] == 1 and not terminated
        assert truncated == (trial == env.max_trials)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(action)
    stops = PhyPlanEnv("Launch")
    stops.reset(options={"goal": landing})
    assert stops.step(action)[2] and env.reset(options={"goal": (3.0, 3.0)})[1]["goal"].tolist() == [3.0, 3.0]
    assert env.step(action)[4]["first_success_trial"] == 0  # none yet: 0, never None


def test_realistic_env_pickles_continues_and_passes_the_checker():
    env = _realistic("Slide")
    env.reset(seed=5)
    action = reference_action(env)
    env.step(action)
    clone = pickle.loads(pickle.dumps(env))
    a, b = env.step(action), clone.step(action)
    assert a[1] == b[1] and a[4]["material_params"] == b[4]["material_params"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(_realistic("Launch"), skip_render_check=True)


@pytest.mark.parametrize("kwargs, message", [
    ({"setting": "noisy"}, "'noisy'"),
    ({"setting": None}, "None"),
    ({"perception": "lidar"}, "'lidar'"),
    ({"actuation_noise": -0.5}, "-0.5"),
    ({"actuation_noise": float("nan")}, "nan"),
    ({"physics_variation": "high"}, "'high'"),
    ({"physics_variation": True}, "True"),
    ({"terminate_on_success": "no"}, "'no'"),
])
def test_bad_realism_arguments_raise_naming_the_value(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PhyPlanEnv("Launch", **kwargs)


@pytest.mark.parametrize("task", sorted(TASKS))
def test_the_description_declares_the_settings_spreads_and_hides_every_draw(task):
    ideal = PhyPlanEnv(task).description.tolerances
    assert ideal.exact and not ideal.camera_perception and len(ideal.controls) == len(TASKS[task]().controls)
    half = PhyPlanEnv(task, setting="realistic", actuation_noise=0.5, physics_variation=0.5)
    env = _realistic(task)
    declared = env.description.tolerances
    assert declared.camera_perception and not declared.exact
    assert (declared.friction_scale, declared.restitution_shift, declared.bob_mass_scale) == (
        realism.FRICTION_SPREAD, realism.RESTITUTION_SPREAD, realism.BOB_MASS_SPREAD)
    assert declared.placement == ExecutionTolerance(realism.POSITION_ERROR.systematic, realism.POSITION_ERROR.per_trial)
    layout = env.description.layout
    for index, tolerance in enumerate(declared.controls):
        spread = realism.control_error(layout, index)
        assert (tolerance.calibration_sd, tolerance.repeatability_sd) == (spread.systematic, spread.per_trial)
        assert half.description.tolerances.controls[index].repeatability_sd == pytest.approx(0.5 * spread.per_trial)
    assert half.description.tolerances.friction_scale == pytest.approx(0.5 * realism.FRICTION_SPREAD)
    # Two contexts draw different physics, but agents see the same description (the start aside,
    # which the camera estimates afresh).
    env.reset(seed=1)
    first = env.description.tolerances
    info = env.step(reference_action(env))[4]
    env.reset(seed=2)
    assert env.description.tolerances == first == declared
    nominal = {variant.option: variant.material for variant in catalog.TOOL_CATALOG}
    for tool in info["tool_params"]:
        if "friction" in tool:  # the true draw stays within the declared range
            nominal_friction = nominal[tool["option"]].friction
            assert abs(tool["friction"] - nominal_friction) <= declared.friction_scale * nominal_friction + 1e-12
            assert abs(tool["restitution"] - nominal[tool["option"]].restitution) <= declared.restitution_shift + 1e-12
