"""Shared fixtures: every suite-wide test is parametrised over the registered tasks."""
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import pytest  # noqa: E402

from phyplan_agents.runtime import setup_runtime  # noqa: E402

setup_runtime()  # before MUJOCO_GL=egl initialises EGL and a test imports torch.optim

import phyplan_envs  # noqa: E402


@pytest.fixture(params=phyplan_envs.ENV_IDS)
def env_id(request) -> str:
    return request.param


@pytest.fixture
def env(env_id):
    environment = gym.make(env_id)
    yield environment
    environment.close()
