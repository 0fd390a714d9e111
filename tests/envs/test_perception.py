"""Camera perception: the camera model's conventions against MuJoCo's renderer, the depth noise model,
the estimators on every task's frames (occlusion included) and the env's ``perception`` switch."""
import colorsys
import dataclasses
import warnings
from math import erf

import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import phyplan_envs
from phyplan_envs import PhyPlanEnv, perception
from phyplan_envs.perception import (CameraModel, ColourSegmenter, PerceptionError, RGBDSensor, SceneMasks,
                                     SensorNoise, perceive)
from phyplan_envs.rendering import RGBDRenderer, make_renderer
from tests.support.actions import reference_action

# Bounds from benchmarks/perception_error.py (50 goals a task: goal p90 <= 0.7 cm, worst 0.9 cm; start
# p90 <= 0.5 cm), with margin for the few seeds drawn here.
GOAL_BOUND = 0.015
START_BOUND = 0.012


def clean_frame(env: PhyPlanEnv):
    """The workspace camera's noise-free RGB-D frame of the env's current scene and its camera model."""
    scene, placement = env._scene, env.task.workspace_camera
    sensor = RGBDSensor(scene.model, scene.workspace_camera, placement.width, placement.height)
    rgb, depth = sensor.capture(env._simulator.data)
    camera = sensor.camera(env._simulator.data)
    sensor.close()
    return rgb, depth, camera


def geom_masks(env: PhyPlanEnv) -> SceneMasks:
    """Ground-truth masks from MuJoCo's segmentation rendering (geom ids) of the workspace camera."""
    scene, placement, model = env._scene, env.task.workspace_camera, env._scene.model
    renderer = mujoco.Renderer(model, height=placement.height, width=placement.width)
    renderer.enable_segmentation_rendering()
    renderer.update_scene(env._simulator.data, camera=scene.workspace_camera)
    ids = renderer.render()[..., 0]
    renderer.close()
    goal_body = model.body("goal").id
    goal_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == goal_body]
    return SceneMasks(goal=np.isin(ids, goal_geoms), object=ids == env._scene.object_geom)


def test_projection_round_trip():
    env = PhyPlanEnv("Launch")
    env.reset(seed=0)
    camera = CameraModel.from_mujoco(env._scene.model, env._simulator.data, env._scene.workspace_camera, 640, 480)
    assert camera.fx == camera.fy == pytest.approx(240 / np.tan(np.radians(25.0)))  # fovy 50 degrees, 480 rows
    points = np.random.default_rng(0).uniform((-0.6, -0.6, 0.0), (0.2, 0.2, 0.4), (50, 3))
    uv, depth = camera.project(points)
    assert np.all(depth > 0)
    np.testing.assert_allclose(camera.back_project(uv, depth), points, atol=1e-9)


def test_camera_conventions_match_the_rendered_image():
    """A known world point lands on its pixel, and depth is the distance along the optical axis."""
    env = PhyPlanEnv("Launch")
    env.reset(seed=0)
    rgb, depth, camera = clean_frame(env)
    ball = geom_masks(env).object
    rows, cols = np.nonzero(ball)
    (u, v), = camera.project(np.array([env.task.object.start]))[0]
    assert abs(cols.mean() + 0.5 - u) < 1.0 and abs(rows.mean() + 0.5 - v) < 1.0
    # The bottom corners of the image see the floor 25+ degrees off the axis, where a range along the ray
    # would differ from the axial depth by over 10%: back-projected, they must lie on the floor.
    corners = np.zeros_like(depth, dtype=bool)
    corners[-20:, :20] = corners[-20:, -20:] = True
    floor = camera.back_project_pixels(depth.astype(float), corners)
    np.testing.assert_allclose(floor[:, 2], 0.0, atol=0.002)


def test_depth_noise_grows_with_range_as_documented():
    noise = SensorNoise()
    rng = np.random.default_rng(0)
    rgb = np.full((200, 200, 3), 128, np.uint8)
    spreads = []
    for distance in (1.0, 2.0, 3.0):
        _, noisy = noise.apply(rgb, np.full((200, 200), distance), rng)
        valid = noisy > 0
        assert abs(1 - valid.mean() - noise.dropout) < 0.002
        np.testing.assert_allclose(noisy[valid] / noise.resolution, np.round(noisy[valid] / noise.resolution),
                                   atol=1e-3)  # millimetre steps
        spread = np.std(noisy[valid] - distance)
        assert spread == pytest.approx(float(noise.depth_sigma(distance)), rel=0.05)
        spreads.append(spread)
    assert spreads[0] < spreads[1] < spreads[2]


def test_rgb_noise_draws_whole_grey_levels_from_the_rounded_gaussian():
    noise = SensorNoise()
    grey = np.full((300, 300, 3), 128, np.uint8)
    offsets = noise.apply(grey, np.ones((300, 300)), np.random.default_rng(0))[0].astype(int) - 128
    for k in range(-4, 5):  # each offset's frequency against P(k - 1/2 < sigma z < k + 1/2)
        probability = 0.5 * (erf((k + 0.5) / (noise.rgb_sigma * np.sqrt(2))) - erf((k - 0.5) / (noise.rgb_sigma * np.sqrt(2))))
        assert np.mean(offsets == k) == pytest.approx(probability, abs=0.003)
    assert abs(offsets.mean()) < 0.02 and offsets.std() == pytest.approx(np.hypot(noise.rgb_sigma, np.sqrt(1 / 12)),
                                                                          rel=0.01)
    # Clipped at the ends of the grey scale; no noise for sigma 0.
    black, _ = noise.apply(np.zeros((100, 100, 3), np.uint8), np.ones((100, 100)), np.random.default_rng(1))
    assert black.min() == 0 and 0 < black.mean() < noise.rgb_sigma
    clean, _ = SensorNoise(rgb_sigma=0.0).apply(grey, np.ones((300, 300)), np.random.default_rng(2))
    assert np.array_equal(clean, grey)
    with pytest.raises(ValueError, match="-1.0"):
        perception.rounded_gaussian_table(-1.0)


def test_depth_noise_table_holds_the_standard_normals_quantiles():
    table = perception.standard_normal_table()
    assert len(table) == perception.QUANTILE_LEVELS and np.all(np.diff(table) > 0)
    np.testing.assert_array_equal(table, -table[::-1])  # symmetric about 0
    assert table.std() == pytest.approx(1.0, abs=1e-4) and 4.3 < table.max() < 4.35  # its tails end at 4.3 sigma
    assert np.searchsorted(table, 1.0) / len(table) == pytest.approx(0.8413, abs=1e-4)  # Phi(1)


def test_colour_segmenter_masks_equal_the_thresholds_on_the_whole_image():
    """The segmenter computes hue only where a mask can be true; its masks must be the thresholds'
    on the whole image's HSV."""
    segmenter = ColourSegmenter()
    env = PhyPlanEnv("Slide", perception="camera", image_observations=True)
    frame = env.reset(seed=3)[0]["rgb"]
    random = np.random.default_rng(0).integers(0, 256, size=(120, 160, 3), dtype=np.uint8)
    for rgb in (frame, random):
        hue, saturation, value = perception.hsv(rgb)
        red = (np.minimum(hue, 360.0 - hue) <= segmenter.red_hue) & (saturation >= segmenter.goal_saturation) \
            & (value >= segmenter.goal_value)
        for kind, expected in (("ball", (hue >= 45.0) & (hue <= 75.0) & (saturation >= 0.5)),
                               ("puck", (hue >= 200.0) & (hue <= 280.0) & (saturation >= 0.12) & (value <= 0.35))):
            description = dataclasses.replace(env.description,
                                              object=dataclasses.replace(env.description.object, kind=kind))
            masks = segmenter.segment(rgb, None, description)
            assert np.array_equal(masks.goal, red) and np.array_equal(masks.object, expected)
            assert masks.goal.any() or rgb is random  # the frame's goal is found
    env.close()


def test_sensor_renderer_settings_reach_mujoco_and_leave_the_model_alone():
    env = PhyPlanEnv("Launch", perception="camera")
    env.reset(seed=0)
    model = env._scene.model
    quality = (model.vis.quality.shadowsize, model.vis.quality.offsamples, model.vis.global_.offwidth)
    context = env._sensor._renderer.context
    assert (context.shadowSize, context.offSamples) == (perception.SENSOR_SHADOW_SIZE, perception.SENSOR_MULTISAMPLES)
    assert (context.offWidth, context.offHeight) == (env.task.workspace_camera.width, env.task.workspace_camera.height)
    assert quality == (4096, 4, 1280)  # the model keeps MuJoCo's defaults (the video renderer uses them)
    env.close()


def test_one_pass_rgbd_renderer_equals_mujocos_colour_and_depth_passes():
    env = PhyPlanEnv("Bounce")
    env.reset(seed=0)
    model, data, camera = env._scene.model, env._simulator.data, env._scene.workspace_camera
    rgbd = RGBDRenderer(model, camera, 240, 320, shadow_size=1024, multisamples=0)
    rgb, depth = rgbd.render(data)
    rgbd.close()
    plain = make_renderer(model, 240, 320, shadow_size=1024, multisamples=0)
    plain.update_scene(data, camera=camera)
    expected_rgb = plain.render().copy()
    plain.enable_depth_rendering()
    expected_depth = plain.render()
    plain.close()
    assert np.array_equal(rgb, expected_rgb) and rgb.flags.c_contiguous
    # The sky: the colour pass draws the skybox (hundreds of metres away), the flat pass nothing (the far
    # plane); both lie far beyond any sensor's range. Elsewhere the depth is the same, up to the float32
    # arithmetic of mujoco.Renderer's conversion.
    sky = expected_depth > 100
    assert 0 < sky.mean() < 0.5 and depth[sky].min() > 100 and expected_depth[sky].min() > 1000
    np.testing.assert_allclose(depth[~sky], expected_depth[~sky], rtol=1e-6)
    with pytest.raises(ValueError, match="camera_id"):
        RGBDRenderer(model, model.ncam, 240, 320)
    with pytest.raises(RuntimeError, match="closed"):
        rgbd.render(data)
    env.close()


def test_rgbd_renderers_of_one_thread_share_an_opengl_context_and_keep_their_own_images():
    envs = [PhyPlanEnv(task) for task in ("Launch", "Bridge")]
    renderers, frames = [], []
    for env in envs:
        env.reset(seed=0)
        renderer = RGBDRenderer(env._scene.model, env._scene.workspace_camera, 120, 160, multisamples=0)
        renderers.append(renderer)
        frames.append(renderer.render(env._simulator.data))
    assert renderers[0]._gl is renderers[1]._gl
    renderers[0].close()  # the other keeps rendering its own scene into its own framebuffer
    rgb, depth = renderers[1].render(envs[1]._simulator.data)
    assert np.array_equal(rgb, frames[1][0]) and np.array_equal(depth, frames[1][1])
    assert not np.array_equal(frames[0][0], frames[1][0])
    renderers[1].close()
    for env in envs:
        env.close()


def test_an_image_sized_framebuffer_renders_the_same_pixels():
    env = PhyPlanEnv("Bridge")
    env.reset(seed=0)
    model, data, camera = env._scene.model, env._simulator.data, env._scene.workspace_camera
    frames = []
    for renderer in (mujoco.Renderer(model, height=240, width=320), make_renderer(model, 240, 320)):
        renderer.update_scene(data, camera=camera)
        frames.append(renderer.render().copy())
        renderer.close()
    assert np.array_equal(*frames)
    for bad in ({"height": 0}, {"shadow_size": 0}, {"multisamples": -1}, {"multisamples": 1.5}):
        arguments = {"height": 240, "width": 320, **bad}
        with pytest.raises(ValueError, match=f"{next(iter(bad))} must be an integer"):
            make_renderer(model, **arguments)
    env.close()


@pytest.mark.parametrize("task", phyplan_envs.TASK_NAMES)
def test_workspace_camera_sees_the_object_and_the_whole_goal_distribution(task):
    env = PhyPlanEnv(task)
    env.reset(seed=0)
    placement = env.task.workspace_camera
    camera = CameraModel.from_mujoco(env._scene.model, env._simulator.data, env._scene.workspace_camera,
                                     placement.width, placement.height)
    rng = np.random.default_rng(0)
    spec = env.task.goal
    half = spec.half_size + 2 * spec.wall_half_thickness
    goals = [env.task.sample_goal(rng) for _ in range(300)]
    corners = [(gx + sx * half, gy + sy * half, spec.height) for gx, gy in goals for sx in (-1, 1) for sy in (-1, 1)]
    uv, depth = camera.project(np.array(corners + [env.task.object.start]))
    assert np.all(depth > 0.5)
    assert np.all((uv >= 10) & (uv <= (placement.width - 10, placement.height - 10)))


@pytest.mark.parametrize("task", phyplan_envs.TASK_NAMES)
def test_estimates_of_every_task_within_bounds(task):
    env = PhyPlanEnv(task, perception="camera")
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        assert np.linalg.norm(obs["goal"] - info["goal"]) < GOAL_BOUND
        assert np.linalg.norm(obs["object_start"] - np.asarray(env.task.object.start)) < START_BOUND
        assert not np.array_equal(obs["goal"], info["goal"].astype(np.float32))  # an estimate, not the truth
    env.close()


def test_colour_masks_match_the_rendered_segmentation_and_a_plugged_in_segmenter_works():
    env = PhyPlanEnv("Launch")
    env.reset(seed=1)
    rgb, depth, camera = clean_frame(env)
    truth = geom_masks(env)
    colour = ColourSegmenter().segment(rgb, depth, env.description)
    for found, true in ((colour.goal, truth.goal), (colour.object, truth.object)):
        assert np.count_nonzero(found & true) / np.count_nonzero(found | true) > 0.85

    class GroundTruthSegmenter:
        def segment(self, rgb, depth, description):
            return truth

    estimates = perceive(rgb, depth, camera, env.description, segmenter=GroundTruthSegmenter())
    assert np.linalg.norm(estimates.goal - env.goal) < GOAL_BOUND


def test_partly_occluded_goal_is_still_estimated():
    """A Ricochet goal seen past the pillar and the ball: a good part of it is hidden."""
    env = PhyPlanEnv("Ricochet", perception="camera")
    goal = np.array([0.3, -0.1])  # behind the pillar as the camera sees it
    obs, _ = env.reset(seed=0, options={"goal": goal})
    half = env.task.goal.half_size
    corners = np.array([[goal[0] + sx * half, goal[1] + sy * half, 0.0] for sx, sy in ((-1, -1), (1, -1), (1, 1),
                                                                                     (-1, 1))])
    uv, _ = env._sensor.camera(env._simulator.data).project(corners)
    area = 0.5 * abs(np.dot(uv[:, 0], np.roll(uv[:, 1], 1)) - np.dot(uv[:, 1], np.roll(uv[:, 0], 1)))
    assert env._perceived.goal_pixels < 0.5 * area  # 119 of 394 pixels are seen
    assert np.linalg.norm(obs["goal"] - goal) < GOAL_BOUND


def test_invisible_goal_raises():
    env = PhyPlanEnv("Slide")
    env.reset(seed=0)
    rgb, depth, camera = clean_frame(env)
    grey = np.full_like(rgb, 128)
    with pytest.raises(PerceptionError, match="goal is not visible"):
        perceive(grey, depth, camera, env.description)


def test_camera_setting_is_deterministic_and_rewards_use_the_truth():
    camera_envs = [PhyPlanEnv("Launch", perception="camera", image_observations=True) for _ in range(2)]
    exact = PhyPlanEnv("Launch")
    first, second = (env.reset(seed=7) for env in camera_envs)
    for key in ("goal", "object_start", "rgb", "depth"):
        np.testing.assert_array_equal(first[0][key], second[0][key])
    assert camera_envs[0].observation_space.contains(first[0])
    assert first[0]["rgb"].dtype == np.uint8 and first[0]["depth"].dtype == np.float32
    _, exact_info = exact.reset(seed=7)
    np.testing.assert_array_equal(first[1]["goal"], exact_info["goal"])
    np.testing.assert_array_equal(np.float32(camera_envs[0].description.object.start), first[0]["object_start"])
    action = reference_action(exact)
    _, camera_reward, *_, camera_info = camera_envs[0].step(action)
    _, exact_reward, *_, exact_info = exact.step(action)
    assert camera_reward == exact_reward
    np.testing.assert_array_equal(camera_info["goal"], exact_info["goal"])
    # The next context's frame comes from that context's own stream: one env played a trial, the
    # other none, and both see the same noise.
    next_first, next_second = (env.reset()[0] for env in camera_envs)
    for key in ("goal", "depth"):
        np.testing.assert_array_equal(next_first[key], next_second[key])


def test_gymnasium_check_env_with_camera_perception_and_images():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(PhyPlanEnv("Bridge", perception="camera", image_observations=True), skip_render_check=True)


def test_exact_perception_is_untouched():
    env = PhyPlanEnv("Slide")
    obs, info = env.reset(seed=3)
    assert set(obs) == {"goal", "object_start", "last_outcome", "last_reward", "trials_left"}
    np.testing.assert_array_equal(obs["goal"], info["goal"].astype(np.float32))
    assert env.description.object.start == env.task.object.start
    assert env._sensor is None  # no camera is rendered


def test_bad_perception_mode_is_rejected():
    with pytest.raises(ValueError, match="'lidar'"):
        PhyPlanEnv("Launch", perception="lidar")


def test_hsv_matches_the_textbook_conversion_on_every_channel_order():
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, size=(64, 48, 3), dtype=np.uint8)
    rgb[0, :4] = [(0, 0, 0), (255, 255, 255), (128, 128, 128), (255, 0, 0)]  # greys have hue 0
    hue, saturation, value = perception.hsv(rgb)
    expected = np.array([colorsys.rgb_to_hsv(*(pixel / 255.0)) for pixel in rgb.reshape(-1, 3)]).reshape(64, 48, 3)
    np.testing.assert_allclose(hue, 360.0 * expected[..., 0], atol=1e-3)
    np.testing.assert_allclose(saturation, expected[..., 1], atol=1e-6)
    np.testing.assert_allclose(value, expected[..., 2], atol=1e-6)
    assert hue[0, :4].tolist() == [0.0, 0.0, 0.0, 0.0] and saturation[0, 0] == 0.0
