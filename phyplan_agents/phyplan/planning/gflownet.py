"""A GFlowNet over tool constructions (paper section 6.2, docs/algorithms.md section 5), written in torch.

A construction is built position by position in a fixed order: the tool option of each slot, then
each material choice. With a fixed order every partial construction has exactly one parent, so the
state graph is a tree and the backward policy is P_B = 1. The forward policy is a small MLP over the
partial construction (one-hot per decided position, zeros for undecided ones), masked to the valid
options: no tool option in two slots (an impossible construction), nothing past a position's count.

Trained so that ``P(x) ~ R'(x) = exp(beta R(x))``, with

* trajectory balance (default): ``(log Z + sum_t log P_F(s_t+1 | s_t) - log R'(x))^2``, log Z learned;
* flow matching: the network's logits are log edge flows ``log F(s -> s')``; at every state the
  inflow (its one parent edge) matches the outflow (the sum over its children), and at a complete
  construction the inflow matches ``R'``. The policy is the softmax of the same logits.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Literal

import numpy as np
import torch
from torch.nn import functional

from phyplan_agents.common.adam import LeanAdam
from phyplan_agents.common.checks import ConfigValueError, check_choices, check_numbers
from phyplan_envs.description import ConstructionSpace

UNDECIDED = -1  # the value of a position not decided yet in a partial construction
_LEAKY_SLOPE = 0.01  # torch.nn.LeakyReLU's default, the policy's activation


@dataclasses.dataclass(frozen=True)
class Trajectories:
    """The trajectories that build N constructions, ready for the policy's forward pass.

    :param chosen: (N, P) the option taken at each step (the constructions).
    :param encodings: (P, N, E) the encoded state before each step.
    :param invalid: (P, N, width) the options not valid at each of those states.
    """

    chosen: torch.Tensor
    encodings: torch.Tensor
    invalid: torch.Tensor

    def __getitem__(self, rows: slice) -> Trajectories:
        """The trajectories ``rows`` of these."""
        return Trajectories(self.chosen[rows], self.encodings[:, rows], self.invalid[:, rows])


@dataclasses.dataclass(frozen=True)
class GFlowNetConfig:
    """Training of :func:`train_gflownet`.

    :param objective: ``"tb"`` (trajectory balance, default) or ``"fm"`` (flow matching).
    :param beta: the reward transform ``R' = exp(beta R)`` (authors: 4).
    :param hidden: width of the policy MLP's two hidden layers.
    :param steps: gradient steps.
    :param batch_size: constructions sampled per step.
    :param learning_rate: Adam's step size for the network.
    :param log_z_learning_rate: Adam's step size for log Z (trajectory balance; it starts at the
        importance-sampling estimate from the first samples, which saves most of its steps).
    :param exploration: chance of a uniform valid option at each decision of the training samples
        (both objectives hold for any sampler, and it keeps low-reward constructions in sight).
    :param rounds: how often the training samples are drawn: each round samples the batches of its
        ``steps / rounds`` steps at once from the current policy and asks for their rewards in one
        call (one batched MCTS for all its new constructions: proxy calls cost far more than
        candidates). Later steps of a round train on a slightly older policy's samples, which both
        objectives allow.
    """

    objective: Literal["tb", "fm"] = "tb"
    beta: float = 4.0
    hidden: int = 64
    steps: int = 150
    batch_size: int = 32
    learning_rate: float = 1e-2
    log_z_learning_rate: float = 0.1
    exploration: float = 0.1
    rounds: int = 2

    def __post_init__(self):
        check_choices(self, {"objective": ("tb", "fm")})
        check_numbers(self, positive=("steps", "rounds"))
        if self.rounds > self.steps:
            raise ConfigValueError("rounds", f"GFlowNetConfig.rounds must be in 1..steps ({self.steps}), "
                                             f"got {self.rounds!r}")


class ConstructionGFlowNet(torch.nn.Module):
    """The forward policy over a task's constructions and its log partition function.

    :param space: the constructions (``TaskDescription.constructions``).
    :param hidden: width of the MLP's two hidden layers.
    """

    def __init__(self, space: ConstructionSpace, hidden: int = 64):
        super().__init__()
        self.space = space
        self._offsets = np.cumsum((0,) + space.option_counts[:-1])  # where each position's one-hot starts
        self._encoding_size = sum(space.option_counts)
        self.net = torch.nn.Sequential(
            torch.nn.Linear(self._encoding_size, hidden), torch.nn.LeakyReLU(),
            torch.nn.Linear(hidden, hidden), torch.nn.LeakyReLU(),
            torch.nn.Linear(hidden, space.width))
        self.log_z = torch.nn.Parameter(torch.zeros(()))

    def encode(self, partial: np.ndarray) -> torch.Tensor:
        """(N, sum of the option counts): one-hot of each decided position's option."""
        encoding = torch.zeros(len(partial), self._encoding_size)
        rows, positions = np.nonzero(partial != UNDECIDED)
        encoding[rows, self._offsets[positions] + partial[rows, positions]] = 1.0
        return encoding

    def forward(self, encoding: torch.Tensor) -> torch.Tensor:
        """The MLP's logits (N, width) of encoded states (N, sum of the option counts).

        The layers of ``net`` applied as functions: the same kernels as calling ``net``, without a
        module call's hook machinery per layer (the training's steps are mostly such overhead).
        """
        first, _, second, _, last = self.net
        hidden = functional.leaky_relu(functional.linear(encoding, first.weight, first.bias), _LEAKY_SLOPE)
        hidden = functional.leaky_relu(functional.linear(hidden, second.weight, second.bias), _LEAKY_SLOPE)
        return functional.linear(hidden, last.weight, last.bias)

    def logits(self, partial: np.ndarray, position: int) -> torch.Tensor:
        """(N, width) logits of the options for ``position``; -inf where an option is not valid."""
        valid = torch.as_tensor(self.space.valid_options(partial, position))
        return self(self.encode(partial)).masked_fill(~valid, -torch.inf)

    @torch.no_grad()
    def sample(self, n: int, rng: np.random.Generator, exploration: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """``n`` constructions (n, P) from the policy mixed with ``exploration`` of uniform valid
        options, and the log probability (n,) that this sampler draws each."""
        partial = np.full((n, self.space.n_positions), UNDECIDED, dtype=np.int64)
        log_q = np.zeros(n)
        for position in range(self.space.n_positions):
            logits = self.logits(partial, position)
            policy = torch.softmax(logits, dim=1).numpy()
            valid = np.isfinite(logits.numpy())
            probabilities = (1 - exploration) * policy + exploration * valid / valid.sum(axis=1, keepdims=True)
            cumulative = np.cumsum(probabilities, axis=1)
            draws = rng.random((n, 1)) * cumulative[:, -1:]
            partial[:, position] = np.minimum((cumulative < draws).sum(axis=1), self.space.width - 1)
            log_q += np.log(probabilities[np.arange(n), partial[:, position]])
        return partial, log_q

    def trajectories(self, constructions: np.ndarray) -> Trajectories:
        """The states along the trajectories that build ``constructions`` (N, P), encoded once (a
        training round's samples are encoded at the round's start, not at each step)."""
        constructions = np.asarray(constructions, dtype=np.int64)
        n, n_positions = constructions.shape
        step, position = np.arange(n_positions)[:, None, None], np.arange(n_positions)[None, None, :]
        states = np.where(position >= step, UNDECIDED, constructions[None])  # states[t]: the state before step t
        valid = np.stack([self.space.valid_options(states[t], t) for t in range(n_positions)])
        return Trajectories(torch.as_tensor(constructions), self.encode(states.reshape(-1, n_positions)).view(
            n_positions, n, -1), ~torch.as_tensor(valid))

    def _step_logits(self, paths: Trajectories) -> torch.Tensor:
        """(P, N, width) the logits at each state along ``paths``, from one forward pass over all those states."""
        n_positions, n, size = paths.encodings.shape
        logits = self(paths.encodings.reshape(n_positions * n, size)).view(n_positions, n, -1)
        return logits.masked_fill(paths.invalid, -torch.inf)

    def log_prob(self, constructions: np.ndarray | Trajectories) -> torch.Tensor:
        """(N,) log P(x): the sum of the policy's log probabilities along the (only) trajectory to x."""
        paths = constructions if isinstance(constructions, Trajectories) else self.trajectories(constructions)
        return torch.log_softmax(self._step_logits(paths), dim=2).gather(2, paths.chosen.T[..., None])[..., 0].sum(0)

    def loss(self, constructions: np.ndarray | Trajectories, log_rewards: torch.Tensor, objective: str = "tb"
             ) -> torch.Tensor:
        """The mean trajectory-balance (``"tb"``) or flow-matching (``"fm"``) loss of the trajectories to ``constructions``."""
        paths = constructions if isinstance(constructions, Trajectories) else self.trajectories(constructions)
        if objective == "tb":
            return (self.log_z + self.log_prob(paths) - log_rewards).square().mean()
        steps = self._step_logits(paths)
        inflows = steps.gather(2, paths.chosen.T[..., None])[..., 0]  # (P, N)
        outflows = torch.cat([torch.logsumexp(steps[1:], dim=2), log_rewards[None]])
        return (inflows - outflows).square().sum(0).mean()

    @torch.no_grad()
    def distribution(self) -> tuple[np.ndarray, np.ndarray]:
        """Every valid construction (M, P) and the probability the policy samples it (M,)."""
        constructions = self.space.enumerate()
        return constructions, self.log_prob(constructions).exp().numpy()

    def top_k(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` most probable constructions (k, P) and their probabilities, most probable first."""
        constructions, probabilities = self.distribution()
        order = np.argsort(-probabilities, kind="stable")[:k]
        return constructions[order], probabilities[order]


#: ``reward(constructions (n, P)) -> R (n,)``; the GFlowNet learns ``P(x) ~ exp(beta R(x))``.
ConstructionReward = Callable[[np.ndarray], np.ndarray]


def train_gflownet(space: ConstructionSpace, reward: ConstructionReward, config: GFlowNetConfig = GFlowNetConfig(),
                   seed: int = 0, on_step: Callable[[int, ConstructionGFlowNet], None] | None = None
                   ) -> ConstructionGFlowNet:
    """Train a :class:`ConstructionGFlowNet` on ``reward`` for ``config.steps`` steps.

    ``reward`` is called once per round with the round's samples (duplicates included: cache
    expensive rewards in it). ``on_step(step, model)`` runs after every step (e.g. to record Fig. 5).
    """
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = ConstructionGFlowNet(space, config.hidden)
    optimiser = LeanAdam([(p, config.log_z_learning_rate if name == "log_z" else config.learning_rate)
                          for name, p in model.named_parameters()])
    steps_per_round = -(-config.steps // config.rounds)
    for step in range(config.steps):
        batch = step % steps_per_round
        if batch == 0:
            samples, log_q = model.sample(config.batch_size * steps_per_round, rng, config.exploration)
            paths = model.trajectories(samples)
            log_rewards = config.beta * torch.as_tensor(np.asarray(reward(samples), dtype=float), dtype=torch.float32)
            if step == 0:  # start log Z at its importance-sampling estimate, log mean(R'(x) / q(x))
                with torch.no_grad():
                    model.log_z.fill_(torch.logsumexp(log_rewards - torch.as_tensor(log_q, dtype=torch.float32), 0)
                                      - np.log(len(samples)))
        rows = slice(batch * config.batch_size, (batch + 1) * config.batch_size)
        loss = model.loss(paths[rows], log_rewards[rows], config.objective)
        loss.backward()
        optimiser.step()
        if on_step is not None:
            on_step(step, model)
    return model
