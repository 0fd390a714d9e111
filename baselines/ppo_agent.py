"""PPO: a stable-baselines3 policy goal -> controls trained on the reference construction; each
trial picks among samples of the policy by GP-UCB.

The paper's PPO baseline (section 7, after Schulman et al. 2017): "trained similarly to DQN and
evaluated via best-of-1000 sampling", adapting within a context through a GP (docs/algorithms.md section 6).
It is a control selector: it plays the task's reference construction.

- ``fit``: SB3 PPO on ``ReferenceTools`` + ``RescaleAction(-1, 1)`` with one trial per episode
  (each episode a fresh context, so PPO learns a goal-conditioned one-shot policy); each SB3
  timestep is one real trial, so ``total_timesteps`` is the fit's real-sample count.
- first trial: the policy's mean action. Later trials (``adaptation="gp-ucb"``, the registered
  ``ppo``): ``candidates`` actions sampled from the policy for this goal, scored by
  ``mu + beta^(1/2) sigma`` of a GP of this context's observed rewards over the normalised
  controls; run the best. With ``adaptation="none"`` (``ppo-noadapt``) each later trial is one
  fresh sample of the policy: its own exploration, with nothing learnt within the context. Both
  variants use the same trained policy (one cached model).

Run it::

    phyplan-eval --agent ppo ppo-noadapt --task Launch --contexts 20
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import ClassVar

import gymnasium as gym
import numpy as np
import torch
from gymnasium.wrappers import FilterObservation, FlattenObservation, RescaleAction, TransformReward
from stable_baselines3 import PPO

from baselines._control_selector import GPUCBSelectorConfig, LearnedControlSelector, context_features
from phyplan_agents import Action, EnvFactory, Observation, TaskDescription
from phyplan_agents.common.checks import check_choices, check_numbers
from phyplan_agents.common.gp_ucb import GPUCB
from phyplan_envs.wrappers import ReferenceTools


@dataclasses.dataclass
class PPOConfig(GPUCBSelectorConfig):
    """PPO's hyperparameters, after the shared ``cache_dir``, ``reward_floor``, ``candidates`` (policy
    samples scored per trial after the first), ``ucb_beta_sqrt`` and ``gp_iterations`` (the reward GP's)
    of :class:`GPUCBSelectorConfig`."""

    total_timesteps: int = 1000
    """SB3 timesteps of training, one real trial each (the paper trains PPO "similarly to DQN": 1000);
    the fit budget caps it, and it is rounded down to whole rollouts so PPO never overruns the budget"""
    rollout_steps: int = 100
    """trials per PPO rollout (SB3's n_steps)"""
    minibatch_size: int = 50
    """SB3's batch_size"""
    epochs: int = 10
    """passes over each rollout (SB3's n_epochs)"""
    learning_rate: float = 3e-4
    """Adam's learning rate (SB3's default)"""
    hidden_size: int = 64
    """width of the policy's and the value function's two hidden layers (SB3's default)"""
    log_std_init: float = -1.0
    """initial log standard deviation of the Gaussian policy in the [-1, 1] action cube. SB3's default, 0
    (a standard deviation of 1), clips about a third of each control's samples to a bound, where the
    reward no longer depends on how far outside the box the mean is, so the mean can drift outside
    and stay there; -1 (0.37) keeps most samples inside (docs/baselines.md, "Known behaviour", has
    the measurements)"""
    adaptation: str = "gp-ucb"
    """how the trials after the first are chosen: ``"gp-ucb"``, the best of ``candidates`` policy samples by
    GP-UCB over this context's rewards; ``"none"``, one fresh policy sample"""

    in_context_fields: ClassVar[tuple[str, ...]] = GPUCBSelectorConfig.in_context_fields + ("adaptation",)
    ADAPTATIONS: ClassVar[tuple[str, ...]] = ("gp-ucb", "none")

    def __post_init__(self):
        super().__post_init__()
        check_numbers(self, positive=("total_timesteps", "rollout_steps", "minibatch_size", "epochs", "learning_rate",
                                      "hidden_size"), finite=("log_std_init",))
        check_choices(self, {"adaptation": self.ADAPTATIONS})

    @property
    def real_samples(self) -> int:
        """Real trials the fit asks for: one per SB3 timestep."""
        return self.total_timesteps


def make_training_env(make_env: EnvFactory, reward_floor: float) -> gym.Env:
    """One context per episode, the reference construction's controls in [-1, 1], the goal as observation."""
    # Bounds of ReferenceTools' dtype: Python floats are float64, and Gymnasium warns when its Box casts them down.
    env = RescaleAction(ReferenceTools(make_env(max_trials=1)), np.float32(-1.0), np.float32(1.0))
    # The other observation entries are the same in every one-trial episode (start, trials left) or
    # zero (last outcome and reward): the goal is the whole context.
    env = FlattenObservation(FilterObservation(env, ["goal"]))
    return TransformReward(env, lambda reward: max(reward, reward_floor))


class PPOAgent(LearnedControlSelector):
    """SB3 PPO with best-of-N GP-UCB selection among policy samples, on the reference construction.

    :param config: hyperparameters; the default is the paper's setting.
    """

    cache_name = "ppo"
    cache_suffix = ".zip"  # SB3's own format

    def __init__(self, config: PPOConfig | None = None):
        super().__init__(config or PPOConfig())
        self.model: PPO | None = None
        self.gp_ucb = GPUCB(self.config.ucb_beta_sqrt, self.config.gp_iterations)

    # --- training -----------------------------------------------------------------------------------
    def train(self, make_env: EnvFactory, samples: int, seed: int) -> None:
        config = self.config
        if samples < 2:
            raise ValueError(f"PPO needs at least 2 real samples (one minibatch of 2), got a budget of {samples}")
        rollout = min(config.rollout_steps, samples)
        env = make_training_env(make_env, config.reward_floor)
        # gamma = 0: an episode is one trial, so a return is that trial's reward and nothing is bootstrapped
        # (SB3 would otherwise add gamma * V(next goal) at every time-limit truncation).
        self.model = PPO("MlpPolicy", env, n_steps=rollout, batch_size=min(config.minibatch_size, rollout),
                         n_epochs=config.epochs, learning_rate=config.learning_rate, gamma=0.0,
                         policy_kwargs={"net_arch": [config.hidden_size, config.hidden_size],
                                        "log_std_init": config.log_std_init},
                         seed=seed, device="cpu", verbose=0)
        self.model.learn(total_timesteps=samples // rollout * rollout)  # whole rollouts, within the budget
        env.close()

    def save(self, path: Path) -> None:
        self.model.save(path)

    def load(self, path: Path) -> None:
        self.model = PPO.load(path, device="cpu")

    # --- one context ---------------------------------------------------------------------------------
    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        self.controls = self.check_fitted_for(task)
        torch.manual_seed(seed)  # the policy's samples
        self.goal = context_features(obs).astype(np.float32)
        self.gp_ucb.reset(self.controls.physical.construction)
        self.trials_seen = 0

    def act(self, obs: Observation) -> Action:
        if self.trials_seen == 0:
            mean_action, _ = self.model.predict(self.goal, deterministic=True)
            return self.controls.action(mean_action)
        adapting = self.config.adaptation == "gp-ucb"
        candidates = self.policy_samples(self.config.candidates if adapting else 1)
        if not adapting:
            return self.controls.action(candidates[0])
        # No reward model: the GP models the rewards themselves (R_model = 0).
        scores = self.gp_ucb.scores(candidates, np.zeros(len(candidates)))
        return self.controls.action(candidates[np.argmax(scores)])

    def policy_samples(self, n: int) -> np.ndarray:
        """``n`` actions drawn from the policy for this context's goal, in [-1, 1]."""
        goals, _ = self.model.policy.obs_to_tensor(np.repeat(self.goal[None], n, axis=0))
        with torch.no_grad():
            samples = self.model.policy.get_distribution(goals).sample().numpy()
        return np.clip(samples, -1.0, 1.0)  # as SB3 clips its Box actions before stepping

    def observe(self, action: Action, reward: float, outcome_xy: np.ndarray, obs: Observation) -> None:
        if self.config.adaptation == "gp-ucb":
            self.gp_ucb.add(self.controls.unit_of(action), max(reward, self.config.reward_floor), 0.0)
        self.trials_seen += 1


class PPONoAdaptAgent(PPOAgent):
    """PPO without in-context adaptation: the policy's mean, then one fresh policy sample per trial.

    :param config: hyperparameters; its ``adaptation`` must be ``"none"`` (the default here).
    """

    def __init__(self, config: PPOConfig | None = None):
        config = config or PPOConfig(adaptation="none")
        if config.adaptation != "none":
            raise ValueError(f"PPONoAdaptAgent plays without adaptation; got PPOConfig.adaptation={config.adaptation!r}")
        super().__init__(config)
