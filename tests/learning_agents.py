"""Helpers shared by the learning baselines' tests (DQN, PPO, MBPO): they all fit on Launch."""
import gymnasium as gym

LAUNCH = "phyplan/Launch-v0"


class CountingFactory:
    """A ``make_env`` that counts the real trials of the envs it built."""

    def __init__(self, env_id: str = LAUNCH):
        self.env_id, self.steps = env_id, 0

    def __call__(self, **kwargs):
        env = gym.make(self.env_id, **kwargs)
        original_step = env.step

        def counted(action):
            self.steps += 1
            return original_step(action)

        env.step = counted
        return env


def refuse_env(**kwargs):
    raise AssertionError("a cached model must load without building an env")
