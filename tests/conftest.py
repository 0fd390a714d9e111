"""Shared fixtures: every suite-wide test is parametrised over the registered tasks."""
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import phyplan_envs  # noqa: E402


def midpoint_controls(task) -> np.ndarray:
    return np.array([0.5 * (c.low + c.high) for c in task.controls])


def reference_action(env, controls=None) -> dict:
    """The reference construction with the given (default: mid-range) controls."""
    task = env.unwrapped.task
    return {"tools": np.array(task.reference_construction),
            "controls": midpoint_controls(task) if controls is None else np.asarray(controls, dtype=float)}


@pytest.fixture(params=phyplan_envs.ENV_IDS)
def env_id(request) -> str:
    return request.param


@pytest.fixture
def env(env_id):
    environment = gym.make(env_id)
    yield environment
    environment.close()


@pytest.fixture(scope="module")
def launch_env():
    """One Launch env per test module (the learning baselines' tests play on it)."""
    env = gym.make("phyplan/Launch-v0")
    yield env
    env.close()
