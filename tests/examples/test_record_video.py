"""examples/record_video.py frames the whole trial: checked against MuJoCo's own free camera."""
import importlib.util
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

import phyplan_envs

SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "record_video.py"
_spec = importlib.util.spec_from_file_location("record_video", SCRIPT)
record_video = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(record_video)


def mujoco_camera_frame(camera: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, forward and up axes of the free camera ``camera`` as MuJoCo places it."""
    model = mujoco.MjModel.from_xml_string("<mujoco/>")
    assert model.vis.global_.fovy == record_video.FOVY_DEGREES
    data, scene, free = mujoco.MjData(model), mujoco.MjvScene(model, maxgeom=10), mujoco.MjvCamera()
    for key, value in camera.items():
        setattr(free, key, value)
    mujoco.mjv_updateScene(model, data, mujoco.MjvOption(), None, free, mujoco.mjtCatBit.mjCAT_ALL, scene)
    eye = scene.camera[0]
    return np.array(eye.pos), np.array(eye.forward), np.array(eye.up)


@pytest.mark.parametrize("name", list(phyplan_envs.TASKS))
def test_framed_points_are_inside_the_image(name):
    task = phyplan_envs.TASKS[name]()
    rng = np.random.default_rng(0)
    points = rng.uniform((-1.0, -1.0, 0.0), (0.5, 0.5, 3.4), (50, 3))  # a tall path, as Bounce's drop
    aspect = 640 / 480
    camera = record_video.framing_camera(task.camera, points, aspect)
    position, forward, up = mujoco_camera_frame(camera)
    right = np.cross(forward, up)
    offsets = points - position
    depth = offsets @ forward
    tan_half = math.tan(math.radians(record_video.FOVY_DEGREES) / 2)
    vertical, horizontal = np.abs(offsets @ up) / depth, np.abs(offsets @ right) / depth
    assert np.all(depth > 0)
    assert np.all(vertical <= tan_half) and np.all(horizontal <= tan_half * aspect)
    # and the frame is tight: some point reaches the edge, less the margin
    edge = max(vertical.max() / tan_half, horizontal.max() / (tan_half * aspect))
    assert edge > 0.8 / record_video.MARGIN
