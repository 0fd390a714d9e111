"""Fixtures shared by the baselines' tests."""
import gymnasium as gym
import pytest


@pytest.fixture(scope="module")
def launch_env():
    """One Launch env per test module (the learning baselines' tests play on it)."""
    env = gym.make("phyplan/Launch-v0")
    yield env
    env.close()
