"""Suite-wide conformance (dm_control's suite_test style): every registered task, every wrapper."""
import contextlib
import pickle
import warnings

import gymnasium as gym
import mujoco.viewer
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import RescaleAction, TimeAwareObservation, TimeLimit
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import phyplan_envs
from phyplan_envs.task import Goal
from phyplan_envs.wrappers import DiscreteActions, HybridBox, ReferenceTools
from tests.support.actions import reference_action

WRAPPERS = {
    "reference_rescaled": lambda env: RescaleAction(ReferenceTools(env), np.float32(-1.0), np.float32(1.0)),
    "discrete": lambda env: DiscreteActions(env, n=16, seed=0),
    "hybrid_box": HybridBox,
}


def test_registry_has_the_five_tasks():
    assert set(phyplan_envs.TASK_NAMES) == {"Launch", "Slide", "Bounce", "Bridge", "Ricochet"}
    for env_id in phyplan_envs.ENV_IDS:
        assert env_id in gym.registry


def test_make_from_plain_string():
    env = gym.make("phyplan_envs:phyplan/Launch-v0")
    assert env.unwrapped.task.name == "Launch"


def test_gymnasium_check_env(env):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("wrapper", WRAPPERS)
def test_wrappers_pass_both_checkers(env_id, wrapper):
    wrapped = WRAPPERS[wrapper](gym.make(env_id))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(wrapped, skip_render_check=True)
        sb3_check_env(wrapped)


def test_sb3_check_env_on_raw_env(env):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sb3_check_env(env.unwrapped)


def test_same_seed_and_action_is_bit_identical(env_id):
    first, second = gym.make(env_id), gym.make(env_id)
    obs_a, _ = first.reset(seed=123)
    obs_b, _ = second.reset(seed=123)
    for key in obs_a:
        np.testing.assert_array_equal(obs_a[key], obs_b[key])
    action = first.action_space.sample()
    action["tools"] = np.array(first.unwrapped.task.reference_construction)
    out_a = first.step(action)
    out_b = second.step(action)
    assert out_a[1] == out_b[1]
    np.testing.assert_array_equal(out_a[4]["trajectory"].position, out_b[4]["trajectory"].position)
    np.testing.assert_array_equal(out_a[4]["trajectory"].time, out_b[4]["trajectory"].time)
    # The scene is reset before every trial: repeating the action repeats the outcome, both in a
    # new episode and within one (a far goal keeps the episode from ending on success).
    first.reset(seed=123)
    assert first.step(action)[1] == out_a[1]
    # (The goal box's walls can end a trial, so compare trials with the same goal.)
    first.reset(options={"goal": (4.0, 4.0)})
    repeats = [first.step(action)[4]["outcome"] for _ in range(3)]
    np.testing.assert_array_equal(repeats[0], repeats[1])
    np.testing.assert_array_equal(repeats[0], repeats[2])


def test_env_pickles_and_continues_identically(env):
    env.reset(seed=5)
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    action = reference_action(env)
    original = env.unwrapped.step(action)
    copied = clone.step(action)
    assert original[1] == copied[1]
    np.testing.assert_array_equal(original[0]["trials_left"], copied[0]["trials_left"])
    np.testing.assert_array_equal(env.unwrapped.reset()[0]["goal"], clone.reset()[0]["goal"])


def test_make_vec_sync(env_id):
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync")
    obs, _ = vec.reset(seed=0)
    assert obs["goal"].shape == (2, 2)
    action = vec.action_space.sample()
    obs, rewards, terminated, truncated, _ = vec.step(action)
    assert rewards.shape == (2,) and np.all(np.isfinite(rewards))
    vec.close()


def test_make_vec_async():
    vec = gym.make_vec("phyplan/Launch-v0", num_envs=2, vectorization_mode="async")
    vec.reset(seed=0)
    _, rewards, _, _, _ = vec.step(vec.action_space.sample())
    assert np.all(np.isfinite(rewards))
    vec.close()


def test_time_aware_observation_counts_the_trials():
    env = TimeAwareObservation(gym.make("phyplan/Launch-v0"), flatten=False)
    obs, _ = env.reset(options={"goal": (3.0, 3.0)})  # out of reach: all five trials are played
    assert env.observation_space["time"].high[0] == 5
    truncated = False
    while not truncated:
        obs, _, terminated, truncated, _ = env.step(reference_action(env))
        assert not terminated
        assert obs["time"][0] + obs["trials_left"][0] == 5
    assert obs["time"][0] == 5


def test_make_with_max_trials_plays_them_all_without_a_time_limit():
    env = gym.make("phyplan/Launch-v0", max_trials=7)
    assert env.spec.max_episode_steps == 7 and gym.spec("phyplan/Launch-v0").max_episode_steps is None
    layer = env
    while isinstance(layer, gym.Wrapper):
        assert not isinstance(layer, TimeLimit)
        layer = layer.env
    env.reset(options={"goal": (3.0, 3.0)})
    ends = [env.step(reference_action(env))[3] for _ in range(7)]
    assert ends == [False] * 6 + [True]


def test_made_env_pickles_with_its_spec():
    env = gym.make("phyplan/Launch-v0", max_trials=7)
    env.reset(seed=3, options={"goal": (3.0, 3.0)})
    env.step(reference_action(env))
    clone = pickle.loads(pickle.dumps(env))
    assert clone.spec.max_episode_steps == 7 and clone.spec.kwargs["max_trials"] == 7
    original, copied = env.step(reference_action(env)), clone.step(reference_action(clone))
    assert original[1] == copied[1]
    for key in original[0]:
        np.testing.assert_array_equal(original[0][key], copied[0][key])
    assert gym.make(clone.spec).spec.max_episode_steps == 7


def test_human_render_mode_without_a_display_names_rgb_array(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    for make in (lambda: phyplan_envs.PhyPlanEnv("Launch", render_mode="human"),
                 lambda: gym.make("phyplan/Launch-v0", render_mode="human")):
        with pytest.raises(ValueError, match="rgb_array") as error:
            make()
        assert "\n" not in str(error.value) and "no display" in str(error.value)


class FakeViewer:
    """What ``mujoco.viewer.launch_passive`` returns, minus the window: counts the frames shown."""

    def __init__(self, model, data, **_):
        self.model, self.data = model, data
        self.cam = mujoco.MjvCamera()
        self.shown_times: list[float] = []
        self.closed = False

    def lock(self):
        return contextlib.nullcontext()

    def sync(self):
        self.shown_times.append(self.data.time)

    def close(self):
        self.closed = True


def test_human_render_mode_plays_each_trial_in_the_viewer_in_real_time(monkeypatch):
    viewers, naps = [], []
    monkeypatch.setenv("DISPLAY", ":0")

    def launch_passive(model, data, **kwargs):
        viewers.append(FakeViewer(model, data, **kwargs))
        return viewers[-1]

    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch_passive)
    monkeypatch.setattr(phyplan_envs.env.time, "sleep", naps.append)
    env = gym.make("phyplan/Launch-v0", render_mode="human")
    env.reset(seed=0)
    (viewer,) = viewers
    assert viewer.shown_times == [0.0] and viewer.cam.distance == env.unwrapped.task.camera["distance"]
    info = env.step(reference_action(env))[4]
    fps = env.metadata["render_fps"]
    assert len(viewer.shown_times) >= 1 + int(info["sim_time"] * fps)
    assert viewer.shown_times[-1] == pytest.approx(info["sim_time"])  # the trial's end stays on screen
    assert sum(naps) > 0 and max(naps) <= 1.0 / fps  # paced to at most render_fps frames a second
    assert env.render() is None
    env.close()
    assert viewer.closed


def test_episode_is_one_context(env):
    obs, _ = env.reset(seed=0)
    goal = obs["goal"].copy()
    trials = env.unwrapped.max_trials
    far_goal = goal  # the goal never changes within an episode
    for trial in range(trials):
        obs, reward, terminated, truncated, info = env.step(reference_action(env))
        np.testing.assert_array_equal(obs["goal"], far_goal)
        assert obs["trials_left"][0] == trials - trial - 1
        assert obs["last_reward"][0] == pytest.approx(reward, abs=1e-6)
        if terminated:
            assert info["success"]
            break
    assert terminated or truncated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(reference_action(env))


def test_observation_hides_physics(env):
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"goal", "object_start", "last_outcome", "last_reward", "trials_left"}
    _, _, _, _, info = env.step(reference_action(env))
    for key in ("tool_params", "object_params", "trajectory", "sim_time", "outcome", "success"):
        assert key in info


def test_reset_goal_option(env):
    obs, info = env.reset(options={"goal": (-0.3, -0.2)})
    np.testing.assert_allclose(obs["goal"], (-0.3, -0.2), atol=1e-7)


def test_reward_law(env):
    env.reset(options={"goal": (-0.3, -0.4)})
    _, value, _, _, info = env.step(reference_action(env))
    start = np.asarray(env.unwrapped.task.object.start)[:2]
    expected = 1 - np.linalg.norm(info["outcome"] - (-0.3, -0.4)) / np.linalg.norm(start - (-0.3, -0.4))
    assert value == pytest.approx(expected)
    assert info["regret"] == pytest.approx(1 - value)


def test_render_rgb_array(env_id):
    env = gym.make(env_id, render_mode="rgb_array", width=96, height=72)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (72, 96, 3) and frame.dtype == np.uint8 and frame.std() > 1.0
    env.close()


def test_record_trials_gives_frames():
    env = gym.make("phyplan/Launch-v0", render_mode="rgb_array", record_trials=True, width=64, height=48)
    env.reset(seed=0)
    _, _, _, _, info = env.step(reference_action(env))
    frames = info["frames"]
    assert len(frames) >= 1 + int(info["sim_time"] * env.metadata["render_fps"]) - 1
    assert not np.array_equal(frames[0], frames[-1])  # the ball moved
    env.close()


def test_docstrings_follow_the_gymnasium_template(env):
    doc = type(env.unwrapped.task).__doc__
    for section in ("## Description", "## Tools", "## Action Space", "## Goal", "## Observation Space",
                    "## Rewards", "## Starting State", "## Episode End", "## Arguments", "## Version History"):
        assert section in doc, section
    for control in env.unwrapped.task.controls:
        assert control.name in doc, control.name


def test_goal_boxes_publish_their_walls_and_match_the_compiled_scene(env):
    task, model = env.unwrapped.task, env.unwrapped._scene.model
    goal = env.unwrapped.description.goal
    walls = [model.geom(i) for i in range(model.ngeom) if model.geom(i).name.startswith("goal_wall_")]
    if goal.kind == "marker":
        assert goal.wall_height == 0 and not walls
        return
    assert goal == task.goal and len(walls) == 4
    for wall in walls:  # box half sizes: the wall's half height and, across the wall, its half thickness
        assert np.isclose(2 * wall.size[2], goal.wall_height)
        assert np.isclose(min(wall.size[:2]), goal.wall_half_thickness)


def test_a_goal_has_walls_exactly_when_it_is_a_box():
    with pytest.raises(ValueError, match="wall_height=0.0"):
        Goal("box", 0.0)
    with pytest.raises(ValueError, match="'marker'"):
        Goal("marker", 0.0, wall_height=0.02, wall_half_thickness=0.0025)
