"""The network form shared by every skill PINN (docs/algorithms.md section 2).

A PINN maps time ``t`` and the skill's inputs ``p`` (initial state, physical parameters) to the
skill's state ``s(t)`` with the initial conditions built in:

    s(t, p) = s0(p) + v0(p) t + log(1 + t) sin(t) N(x),   x = normalise(t, p),

``N = a * MLP(x)``, the MLP with 5 hidden layers of 10 tanh units (Xavier init) and ``a`` the
skill's acceleration scale: near t = 0, ``N`` is about half the acceleration (``s ~ s0 + v0 t +
s''(0) t^2 / 2``), up to 16 rad/s^2 for the swing, which an MLP of Xavier-scaled weights would need
thousands of steps to reach; scaled, its output is of order one from the start. The envelope
``phi(t) = log(1 + t) sin(t)`` has ``phi(0) = 0`` and ``phi'(0) = [sin t / (1 + t) + log(1 + t) cos t]_0 = 0``,
so ``s(0) = s0`` and ``ds/dt(0) = v0`` hold exactly whatever ``N`` is (``tests/agents/test_pinn.py`` checks
both by autograd). ``phi`` vanishes again at ``t = pi``, where the network could not correct the
initial-condition term: every skill's time domain ends well before (at most 2.4 s).
"""
from __future__ import annotations

import torch
from torch import nn


def envelope(t: torch.Tensor) -> torch.Tensor:
    """log(1 + t) sin(t): zero value and zero slope at t = 0."""
    return torch.log1p(t) * torch.sin(t)


class HardConstrainedMLP(nn.Module):
    """``s0 + v0 t + log(1+t) sin(t) N(x)`` with ``N`` a tanh MLP on inputs scaled to [-1, 1].

    :param input_low: lower bounds of (t, p_1, ..., p_P), used only to scale the MLP's input.
    :param input_high: upper bounds of the same.
    :param n_outputs: dimension K of the state.
    :param output_scale: ``a`` in ``N = a * MLP(x)``.
    :param hidden: units per hidden layer (10 in the released models).
    :param depth: hidden layers (5 in the released models).
    """

    def __init__(self, input_low: list[float], input_high: list[float], n_outputs: int,
                 output_scale: float = 1.0, hidden: int = 10, depth: int = 5):
        super().__init__()
        self.output_scale = float(output_scale)
        self.register_buffer("input_low", torch.tensor(input_low, dtype=torch.float32))
        self.register_buffer("input_high", torch.tensor(input_high, dtype=torch.float32))
        layers: list[nn.Module] = []
        width = len(input_low)
        for _ in range(depth):
            layers += [nn.Linear(width, hidden), nn.Tanh()]
            width = hidden
        layers.append(nn.Linear(width, n_outputs))
        self.mlp = nn.Sequential(*layers)
        for module in self.mlp:
            if isinstance(module, nn.Linear):
                nn.init.xavier_normal_(module.weight)
                nn.init.zeros_(module.bias)

    def forward(self, t: torch.Tensor, params: torch.Tensor, s0: torch.Tensor, v0: torch.Tensor) -> torch.Tensor:
        """The state (N, K) at times ``t`` (N,) for inputs ``params`` (N, P) and initial state (N, K)."""
        return s0 + v0 * t[:, None] + envelope(t)[:, None] * self.output_scale * self.mlp(self._scaled(t, params))

    def value_and_rate(self, t: torch.Tensor, params: torch.Tensor, s0: torch.Tensor, v0: torch.Tensor
                       ) -> tuple[torch.Tensor, torch.Tensor]:
        """The state and its derivative in t, both (N, K), by forward-mode differentiation.

        The tangent dh/dt is carried through every layer alongside h (tanh' = 1 - tanh^2): the
        same numbers as autograd's, at about twice the cost of a forward pass (autograd's jvp
        costs ten times as much on these tiny layers).
        """
        h = self._scaled(t, params)
        dh = torch.zeros_like(h)
        dh[:, 0] = 2.0 / (self.input_high[0] - self.input_low[0])
        for module in self.mlp:
            if isinstance(module, nn.Linear):
                h, dh = module(h), dh @ module.weight.T
            else:
                h = torch.tanh(h)
                dh = (1 - h * h) * dh
        h, dh = self.output_scale * h, self.output_scale * dh
        phi = envelope(t)[:, None]
        dphi = (torch.sin(t) / (1 + t) + torch.log1p(t) * torch.cos(t))[:, None]
        return s0 + v0 * t[:, None] + phi * h, v0 + dphi * h + phi * dh

    def _scaled(self, t: torch.Tensor, params: torch.Tensor) -> torch.Tensor:
        x = torch.cat([t[:, None], params], dim=1)
        return 2.0 * (x - self.input_low) / (self.input_high - self.input_low) - 1.0
