"""DQN, PHYRE-style: a network Q(context, action) -> reward trained on random real trials; each
trial runs the best of N random actions by Q + GP-UCB.

The paper's DQN baseline (section 7, after Bakhtin et al. 2019): "a Deep Q-Network trained on 1000
random state-action-reward samples, with policy inferred by sampling 1000 actions and selecting the
best", adapting within a context through the GP correction of docs/algorithms.md section 3. It is a
control selector: it plays the task's reference construction and chooses only the controls it uses.

- ``fit``: ``real_samples`` uniform random trials, each in a fresh context; Q regresses their
  rewards from (goal, normalised controls).
- each trial: score ``candidates`` uniform random controls by ``Q + mu + beta^(1/2) sigma``, where
  the GP models ``R_real - Q`` over this context's trials (none before the first: Q alone); run the best.

Run it::

    phyplan-eval --agent dqn --task Launch --contexts 20
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch
from torch import nn

from baselines._control_selector import (GPUCBSelectorConfig, LearnedControlSelector, collect_random_samples,
                                         context_features)
from phyplan_agents import Action, EnvFactory, Observation, TaskDescription
from phyplan_agents.common.checks import check_numbers
from phyplan_agents.common.gp_ucb import GPUCB


@dataclasses.dataclass
class DQNConfig(GPUCBSelectorConfig):
    """DQN's hyperparameters, after the shared ``cache_dir``, ``reward_floor``, ``candidates`` (random
    controls scored per trial), ``ucb_beta_sqrt`` and ``gp_iterations`` (the residual GP's) of
    :class:`GPUCBSelectorConfig`."""

    real_samples: int = 1000
    """random real trials (context, action, reward) Q is trained on (the paper's 1000); the fit budget caps it"""
    hidden_size: int = 256
    """width of Q's two hidden layers"""
    train_steps: int = 3000
    """Adam steps of Q's regression"""
    batch_size: int = 64
    """samples per Adam step"""
    learning_rate: float = 1e-3
    """Adam's learning rate"""

    def __post_init__(self):
        super().__post_init__()
        check_numbers(self, positive=("real_samples", "hidden_size", "train_steps", "batch_size", "learning_rate"))


class QNetwork(nn.Module):
    """Q(goal, normalised controls) -> reward; the goal is standardised with the training goals' statistics."""

    def __init__(self, action_dim: int, hidden_size: int, goal_mean: torch.Tensor, goal_std: torch.Tensor):
        super().__init__()
        self.register_buffer("goal_mean", torch.as_tensor(goal_mean, dtype=torch.float32))
        self.register_buffer("goal_std", torch.as_tensor(goal_std, dtype=torch.float32))
        self.layers = nn.Sequential(nn.Linear(2 + action_dim, hidden_size), nn.ReLU(),
                                    nn.Linear(hidden_size, hidden_size), nn.ReLU(),
                                    nn.Linear(hidden_size, 1))

    def forward(self, goals: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        features = torch.cat([(goals - self.goal_mean) / self.goal_std, actions], dim=-1)
        return self.layers(features).squeeze(-1)


class DQNAgent(LearnedControlSelector):
    """PHYRE-style DQN with GP-UCB adaptation, on the task's reference construction.

    :param config: hyperparameters; the default is the paper's setting.
    """

    cache_name = "dqn"

    def __init__(self, config: DQNConfig | None = None):
        super().__init__(config or DQNConfig())
        self.q: QNetwork | None = None
        self.train_losses: list[float] = []  # per Adam step, for inspection and tests
        self.gp_ucb = GPUCB(self.config.ucb_beta_sqrt, self.config.gp_iterations)

    # --- training -----------------------------------------------------------------------------------
    def train(self, make_env: EnvFactory, samples: int, seed: int) -> None:
        data = collect_random_samples(make_env, samples, seed)
        config = self.config
        torch.manual_seed(seed)
        goals = torch.as_tensor(data.goals, dtype=torch.float32)
        actions = torch.as_tensor(data.actions, dtype=torch.float32)
        rewards = torch.as_tensor(np.maximum(data.rewards, config.reward_floor), dtype=torch.float32)
        # With one sample there is no spread; a unit scale keeps the standardisation finite.
        goal_std = goals.std(dim=0) if len(goals) > 1 else torch.ones(2)
        self.q = QNetwork(actions.shape[1], config.hidden_size, goals.mean(dim=0), goal_std.clamp_min(1e-6))
        optimiser = torch.optim.Adam(self.q.parameters(), lr=config.learning_rate)
        self.train_losses = []
        for _ in range(config.train_steps):
            batch = torch.randint(len(rewards), (min(config.batch_size, len(rewards)),))
            loss = nn.functional.mse_loss(self.q(goals[batch], actions[batch]), rewards[batch])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            self.train_losses.append(loss.item())
        self.q.eval()

    def save(self, path: Path) -> None:
        torch.save({"action_dim": self.q.layers[0].in_features - 2, "hidden_size": self.config.hidden_size,
                    "state": self.q.state_dict()}, path)

    def load(self, path: Path) -> None:
        saved = torch.load(path, weights_only=True)
        state = saved["state"]
        self.q = QNetwork(saved["action_dim"], saved["hidden_size"], state["goal_mean"], state["goal_std"])
        self.q.load_state_dict(state)
        self.q.eval()

    # --- one context ---------------------------------------------------------------------------------
    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        self.controls = self.check_fitted_for(task)
        self.rng = np.random.default_rng(seed)
        self.goal = context_features(obs)
        self.gp_ucb.reset(self.controls.physical.construction)

    def q_values(self, unit_controls: np.ndarray) -> np.ndarray:
        """Q of this context's goal and each row of normalised controls."""
        actions = torch.as_tensor(unit_controls, dtype=torch.float32)
        goals = torch.as_tensor(self.goal, dtype=torch.float32).expand(len(actions), 2)
        with torch.no_grad():
            return self.q(goals, actions).numpy().astype(float)

    def act(self, obs: Observation) -> Action:
        candidates = self.controls.sample(self.rng, self.config.candidates)
        scores = self.gp_ucb.scores(candidates, self.q_values(candidates))
        return self.controls.action(candidates[np.argmax(scores)])

    def observe(self, action: Action, reward: float, outcome_xy: np.ndarray, obs: Observation) -> None:
        executed = self.controls.unit_of(action)
        real = max(reward, self.config.reward_floor)  # on Q's scale, so the residual is Q's error
        self.gp_ucb.add(executed, real, self.q_values(executed[None])[0])
