"""MBPO (PILCO-inspired): a GP model of the outcome from (goal, controls) fitted on random real
trials, a policy goal -> controls trained by gradients through the GP's mean, and GP adaptation
within each context.

The paper's MBPO baseline (section 7, after Deisenroth and Rasmussen 2011): "a GP predicts action
values and gradients are used to optimize a policy". It is a control selector: it plays the task's
reference construction. The authors' version silently never trained its policy (the gradient was
lost); here the policy's loss is the negated reward of the GP's predicted outcome, computed
differentiably, and ``tests/baselines/test_mbpo_agent.py`` checks that it falls and reaches every parameter.

- ``fit``: ``real_samples`` uniform random trials, one context each; one exact GP per outcome
  coordinate from (standardised goal, normalised controls); then ``policy_steps`` Adam steps on
  ``-mean_goals R(GP_mean(goal, policy(goal)), goal)`` over the training goals, with
  ``R(p, g) = 1 - |p - g| / |s0 - g|`` (the env's reward).
- each context: the first trial plays ``policy(goal)``; after each trial the GP is conditioned on
  the observed (goal, controls) -> outcome (hyperparameters kept) and the controls are re-optimised
  for this goal by gradient ascent on the updated GP's predicted reward, starting from the policy's.

Run it::

    phyplan-eval --agent mbpo --task Launch --contexts 20
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch
from torch import nn

from baselines._control_selector import (LearnedControlSelector, RealSamples, SelectorConfig, collect_random_samples,
                                         context_features)
from baselines._gp import ExactGP
from phyplan_agents import Action, EnvFactory, Observation, TaskDescription
from phyplan_agents.common.checks import check_numbers
from phyplan_envs.description import reward

# Keeps the distance's gradient finite when a prediction lands exactly on the goal.
_DISTANCE_EPSILON = 1e-9


@dataclasses.dataclass
class MBPOConfig(SelectorConfig):
    """MBPO's hyperparameters, after the shared ``cache_dir`` of :class:`SelectorConfig`."""

    real_samples: int = 1000
    """random real trials the outcome GP is fitted on (the paper gives no figure; DQN's 1000); the fit budget caps it"""
    gp_iterations: int = 50
    """Adam steps of each outcome GP's hyperparameter fit"""
    gp_fit_points: int = 300
    """the hyperparameters are fitted on a random subset of this many samples (each step of an exact
    fit costs n^3); the GP's posterior then conditions on all of them"""
    hidden_size: int = 64
    """width of the policy's two hidden layers"""
    policy_steps: int = 300
    """Adam steps of the policy through the GP mean"""
    policy_batch_size: int = 128
    """training goals per policy step"""
    policy_learning_rate: float = 3e-3
    """the policy's Adam learning rate"""
    adapt_steps: int = 100
    """Adam steps re-optimising a context's controls after each of its trials"""
    adapt_learning_rate: float = 0.05
    """Adam learning rate of that re-optimisation (on the controls' pre-tanh values)"""

    def __post_init__(self):
        super().__post_init__()
        check_numbers(self, positive=("real_samples", "gp_fit_points", "hidden_size", "policy_steps",
                                      "policy_batch_size", "policy_learning_rate", "adapt_learning_rate"),
                      non_negative=("gp_iterations", "adapt_steps"))  # zero steps: keep the initial values


class OutcomeModel:
    """The outcome (x, y) as two independent exact GPs of (standardised goal, normalised controls)."""

    def __init__(self, gps: tuple[ExactGP, ExactGP], goal_mean: torch.Tensor, goal_std: torch.Tensor):
        self.gps, self.goal_mean, self.goal_std = gps, goal_mean, goal_std

    @classmethod
    def fit(cls, data: RealSamples, iterations: int, fit_points: int, rng: np.random.Generator) -> OutcomeModel:
        """Hyperparameters from ``fit_points`` random samples, posterior from all of them."""
        goals = torch.as_tensor(data.goals, dtype=torch.float64)
        # With one sample there is no spread; a unit scale keeps the standardisation finite.
        goal_std = goals.std(dim=0).clamp_min(1e-6) if len(goals) > 1 else torch.ones(2, dtype=torch.float64)
        goal_mean = goals.mean(dim=0)
        inputs = _model_inputs(goals, torch.as_tensor(data.actions), goal_mean, goal_std)
        order = rng.permutation(len(inputs))
        fitted, rest = order[:fit_points], order[fit_points:]
        gps = []
        for outcome in torch.as_tensor(data.outcomes).T:
            gp = ExactGP.fit(inputs[fitted], outcome[fitted], iterations)
            gps.append(gp.conditioned_on(inputs[rest], outcome[rest]))
        return cls(tuple(gps), goal_mean, goal_std)

    def mean(self, goals: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Predicted outcomes (n, 2), differentiable with respect to ``actions`` (and ``goals``)."""
        inputs = _model_inputs(goals, actions, self.goal_mean, self.goal_std)
        return torch.stack([gp.mean(inputs) for gp in self.gps], dim=-1)

    def conditioned_on(self, goal: np.ndarray, action: np.ndarray, outcome: np.ndarray) -> OutcomeModel:
        """A model that has also seen one real trial (same hyperparameters); this one is unchanged."""
        inputs = _model_inputs(torch.as_tensor(goal)[None], torch.as_tensor(action)[None], self.goal_mean,
                               self.goal_std)
        gps = tuple(gp.conditioned_on(inputs, outcome[axis:axis + 1]) for axis, gp in enumerate(self.gps))
        return OutcomeModel(gps, self.goal_mean, self.goal_std)

    def state(self) -> dict:
        return {"gps": [gp.state() for gp in self.gps], "goal_mean": self.goal_mean, "goal_std": self.goal_std}

    @classmethod
    def from_state(cls, state: dict) -> OutcomeModel:
        return cls(tuple(ExactGP.from_state(gp) for gp in state["gps"]), state["goal_mean"], state["goal_std"])


def _model_inputs(goals: torch.Tensor, actions: torch.Tensor, goal_mean: torch.Tensor,
                  goal_std: torch.Tensor) -> torch.Tensor:
    return torch.cat([(goals.double() - goal_mean) / goal_std, actions.double()], dim=-1)


def predicted_reward(model: OutcomeModel, goals: torch.Tensor, actions: torch.Tensor,
                     start_xy: torch.Tensor) -> torch.Tensor:
    """The env's reward of the model's predicted outcomes, differentiable in ``actions``."""
    goals = goals.double()
    return reward(model.mean(goals, actions), goals, start_xy.double(), epsilon=_DISTANCE_EPSILON)


class Policy(nn.Module):
    """Goal -> normalised controls in (-1, 1); the goal is standardised like the outcome model's input."""

    def __init__(self, action_dim: int, hidden_size: int, goal_mean: torch.Tensor, goal_std: torch.Tensor):
        super().__init__()
        self.register_buffer("goal_mean", torch.as_tensor(goal_mean, dtype=torch.float32))
        self.register_buffer("goal_std", torch.as_tensor(goal_std, dtype=torch.float32))
        self.layers = nn.Sequential(nn.Linear(2, hidden_size), nn.Tanh(), nn.Linear(hidden_size, hidden_size),
                                    nn.Tanh(), nn.Linear(hidden_size, action_dim))

    def pre_tanh(self, goals: torch.Tensor) -> torch.Tensor:
        return self.layers((goals.float() - self.goal_mean) / self.goal_std)

    def forward(self, goals: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.pre_tanh(goals))


def policy_loss(policy: Policy, model: OutcomeModel, goals: torch.Tensor, start_xy: torch.Tensor) -> torch.Tensor:
    """The policy's objective: minus the mean predicted reward of its controls over ``goals``."""
    return -predicted_reward(model, goals, policy(goals), start_xy).mean()


class MBPOAgent(LearnedControlSelector):
    """PILCO-inspired model-based policy optimisation through a GP outcome model, on the reference construction.

    :param config: hyperparameters (defaults: see :class:`MBPOConfig`).
    """

    cache_name = "mbpo"
    cache_version = 2  # 2: the GPs saved as their raw hyperparameters and priors, not gpytorch state dicts

    def __init__(self, config: MBPOConfig | None = None):
        super().__init__(config or MBPOConfig())
        self.model: OutcomeModel | None = None
        self.policy: Policy | None = None
        self.policy_losses: list[float] = []  # per policy step, for inspection and tests

    # --- training -----------------------------------------------------------------------------------
    def train(self, make_env: EnvFactory, samples: int, seed: int) -> None:
        data = collect_random_samples(make_env, samples, seed)
        config = self.config
        torch.manual_seed(seed)
        self.model = OutcomeModel.fit(data, config.gp_iterations, config.gp_fit_points, np.random.default_rng(seed))
        start_xy = torch.as_tensor(data.start_xy)
        self.policy = Policy(data.actions.shape[1], config.hidden_size, self.model.goal_mean, self.model.goal_std)
        goals = torch.as_tensor(data.goals)
        optimiser = torch.optim.Adam(self.policy.parameters(), lr=config.policy_learning_rate)
        self.policy_losses = []
        for _ in range(config.policy_steps):
            batch = torch.randint(len(goals), (min(config.policy_batch_size, len(goals)),))
            loss = policy_loss(self.policy, self.model, goals[batch], start_xy)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            self.policy_losses.append(loss.item())
        self.policy.eval()

    def save(self, path: Path) -> None:
        torch.save({"model": self.model.state(), "hidden_size": self.config.hidden_size,
                    "action_dim": self.policy.layers[-1].out_features, "policy": self.policy.state_dict()}, path)

    def load(self, path: Path) -> None:
        saved = torch.load(path, weights_only=True)
        self.model = OutcomeModel.from_state(saved["model"])
        self.policy = Policy(saved["action_dim"], saved["hidden_size"], self.model.goal_mean, self.model.goal_std)
        self.policy.load_state_dict(saved["policy"])
        self.policy.eval()

    # --- one context ---------------------------------------------------------------------------------
    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        self.controls = self.check_fitted_for(task)
        self.goal = torch.as_tensor(context_features(obs))[None]
        self.start_xy = torch.as_tensor(obs["object_start"][:2], dtype=torch.float64)
        self.context_model = self.model  # conditioned on this context's trials as they come
        with torch.no_grad():
            self.policy_pre_tanh = self.policy.pre_tanh(self.goal)[0].double()
        self.planned = torch.tanh(self.policy_pre_tanh)

    def act(self, obs: Observation) -> Action:
        return self.controls.action(self.planned.numpy())

    def observe(self, action: Action, reward: float, outcome_xy: np.ndarray, obs: Observation) -> None:
        self.context_model = self.context_model.conditioned_on(self.goal[0].numpy(), self.controls.unit_of(action),
                                                               np.asarray(outcome_xy, dtype=float))
        self.planned = self.adapted_controls()

    def adapted_controls(self) -> torch.Tensor:
        """Gradient ascent on the context model's predicted reward for this goal, from the policy's controls."""
        pre_tanh = self.policy_pre_tanh.clone().requires_grad_(True)
        optimiser = torch.optim.Adam([pre_tanh], lr=self.config.adapt_learning_rate)
        for _ in range(self.config.adapt_steps):
            loss = -predicted_reward(self.context_model, self.goal, torch.tanh(pre_tanh)[None], self.start_xy)[0]
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        return torch.tanh(pre_tanh.detach())
