"""Adam for the agents' small per-context fits, without ``torch.optim``'s per-step bookkeeping.

The GFlowNet's 150 steps and each residual GP's 40 steps are steps of a few small tensors, where
``torch.optim.Adam``'s framework (hooks, profiler records, state dictionaries, parameter grouping)
costs about as much as the arithmetic. :class:`LeanAdam` makes the same updates with the same
torch operations as ``torch.optim.Adam``'s step (default betas and eps, no weight decay, no
amsgrad), so a fit gives the same parameters to the bit.
"""
from __future__ import annotations

from collections.abc import Sequence

import torch


class LeanAdam:
    """Adam over ``parameters``, each with its learning rate; :meth:`step` applies and clears their gradients.

    A parameter without a gradient is left alone, its step count too, as ``torch.optim.Adam`` does.

    :param parameters: (parameter, learning rate) pairs.
    :param betas: the decay rates of the gradient's mean and of its square.
    :param eps: added to the root of the square's mean.
    """

    def __init__(self, parameters: Sequence[tuple[torch.Tensor, float]], betas: tuple[float, float] = (0.9, 0.999),
                 eps: float = 1e-8):
        for parameter, rate in parameters:
            if not rate > 0:
                raise ValueError(f"LeanAdam: a learning rate must be > 0, got {rate!r}")
        self.parameters = [p for p, _ in parameters]
        self.learning_rates = [float(rate) for _, rate in parameters]
        self.betas, self.eps = betas, eps
        self.means = [torch.zeros_like(p) for p in self.parameters]
        self.squares = [torch.zeros_like(p) for p in self.parameters]
        self.steps = [0] * len(self.parameters)

    @torch.no_grad()
    def step(self) -> None:
        """One Adam update of every parameter that has a gradient; the gradients are cleared."""
        beta1, beta2 = self.betas
        used = [i for i, p in enumerate(self.parameters) if p.grad is not None]
        if not used:
            return
        params, grads = [self.parameters[i] for i in used], [self.parameters[i].grad for i in used]
        means, squares = [self.means[i] for i in used], [self.squares[i] for i in used]
        for i in used:
            self.steps[i] += 1
        torch._foreach_lerp_(means, grads, 1 - beta1)
        torch._foreach_mul_(squares, beta2)
        torch._foreach_addcmul_(squares, grads, grads, 1 - beta2)
        denominators = torch._foreach_sqrt(squares)
        torch._foreach_div_(denominators, [(1 - beta2 ** self.steps[i]) ** 0.5 for i in used])
        torch._foreach_add_(denominators, self.eps)
        torch._foreach_addcdiv_(params, means, denominators,
                                [(self.learning_rates[i] / (1 - beta1 ** self.steps[i])) * -1 for i in used])
        for p in params:
            p.grad = None
