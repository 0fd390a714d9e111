"""The elementary skills: their inputs, initial conditions, governing ODEs and input domains.

One :class:`SkillSpec` per skill (paper section 5, docs/algorithms.md section 2):

======== ======================== =========== ==========================================
skill    inputs (besides t)       state       residual
======== ======================== =========== ==========================================
swing    theta0, omega0           theta       theta'' + (g / L) sin(theta), L = 0.30 m
slide    mu, v0                   s           s'' + mu g, for t <= v0 / (mu g)
throw    vz0, vh0                 dz, dh      dz'' + g, dh''
======== ======================== =========== ==========================================

Sliding stops: the network is trained (data and collocation) only on ``0 <= t <= t_stop`` with
``t_stop = v0 / (mu g)``, the stop time of its own ODE, and is evaluated at ``min(t, t_stop)``
(the "predict until the stop time and clamp" option). MuJoCo's puck stops within a few
milliseconds of ``t_stop``, where ``s`` is flat, so the clamp costs nothing measurable.

:class:`SkillPINN` wraps a :class:`~phyplan_agents.phyplan.pinn.network.HardConstrainedMLP` with its spec;
its ``latent`` parameters (Fig. 3a mode) are trainable scalars that take the place of an input.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable

import torch
from torch import nn

from phyplan_agents.phyplan.pinn.network import HardConstrainedMLP
from phyplan_envs.description import TOOL_GEOMETRY

GRAVITY = 9.81

Inputs = dict[str, torch.Tensor]


@dataclasses.dataclass(frozen=True)
class SkillSpec:
    """What a skill PINN predicts and which physics constrains it.

    :param name: ``"swing"``, ``"slide"``, ``"throw"`` (or a variant's name).
    :param inputs: the network inputs besides ``t``, in column order.
    :param latent: physical parameters that are trainable scalars instead of inputs (Fig. 3a).
    :param outputs: names of the state components.
    :param bounds: ``name -> (low, high)`` for ``t`` and every input: the training domain.
    :param initial_position: ``inputs -> (N, K)`` state at ``t = 0``.
    :param initial_velocity: ``inputs -> (N, K)`` rate at ``t = 0``.
    :param residual: ``(inputs, s, s_tt) -> (N, K)``, zero where the ODE holds; ``inputs`` holds
        ``t``, the network inputs and the latent parameters.
    :param stop_time: ``inputs -> (N,)`` end of the motion (sliding), or ``None``.
    :param acceleration_scale: divides the residual so that the physics loss is dimensionless.
    :param state_scale: divides the data error, for the same reason.
    """

    name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    bounds: dict[str, tuple[float, float]]
    initial_position: Callable[[Inputs], torch.Tensor]
    initial_velocity: Callable[[Inputs], torch.Tensor]
    residual: Callable[[Inputs, torch.Tensor, torch.Tensor], torch.Tensor]
    acceleration_scale: float
    state_scale: float
    latent: tuple[str, ...] = ()
    stop_time: Callable[[Inputs], torch.Tensor] | None = None

    def time_limit(self, inputs: Inputs) -> torch.Tensor:
        """Per-row end of the domain in t: the stop time, capped by the t bound."""
        t_max = self.bounds["t"][1]
        reference = next(iter(inputs.values()))
        limit = torch.full_like(reference, t_max)
        if self.stop_time is not None:
            limit = torch.minimum(limit, self.stop_time(inputs))
        return limit

    def sample_inputs(self, n: int, generator: torch.Generator) -> Inputs:
        """``n`` network inputs uniform in their bounds (no ``t``)."""
        return {name: _uniform(n, self.bounds[name], generator) for name in self.inputs}

    def sample_collocation(self, n: int, generator: torch.Generator, latent: Inputs | None = None) -> Inputs:
        """``n`` collocation points: inputs uniform in their bounds, ``t`` uniform up to the limit."""
        inputs = self.sample_inputs(n, generator)
        inputs.update({k: v.expand(n) for k, v in (latent or {}).items()})
        inputs["t"] = torch.rand(n, generator=generator) * self.time_limit(inputs)
        return inputs


def _uniform(n: int, bounds: tuple[float, float], generator: torch.Generator) -> torch.Tensor:
    low, high = bounds
    return low + (high - low) * torch.rand(n, generator=generator)


def _zeros(inputs: Inputs, k: int = 1) -> torch.Tensor:
    return torch.zeros(len(inputs["t"]), k, dtype=inputs["t"].dtype)


def swing_spec(t_max: float = 0.45, length: float = TOOL_GEOMETRY["pendulum"]["length"]) -> SkillSpec:
    """Pendulum swinging freely from (theta0, omega0); theta the hinge angle from vertical.

    The default domain covers the first quarter swing of every release angle of the tasks
    (pi/12 to pi/2 from rest: the bottom is reached after 0.28-0.33 s) with margin.
    """
    return SkillSpec(
        name="swing", inputs=("theta0", "omega0"), outputs=("theta",),
        bounds={"t": (0.0, t_max), "theta0": (0.0, 1.75), "omega0": (-1.5, 1.5)},
        initial_position=lambda x: x["theta0"][:, None],
        initial_velocity=lambda x: x["omega0"][:, None],
        residual=lambda x, s, s_tt: s_tt + (GRAVITY / length) * torch.sin(s),
        acceleration_scale=GRAVITY / length, state_scale=1.0,
    )


def slide_spec(latent_friction: bool = False) -> SkillSpec:
    """Puck sliding from speed v0 with kinetic friction mu; s the distance travelled.

    The domain (mu in [0.18, 0.6], v0 up to 4.2 m/s) covers every pair friction of Slide and
    Bridge (0.2 to 0.55) and the fastest strike (about 3.8 m/s); its longest slide stops at 2.4 s.
    With ``latent_friction`` mu is a trainable scalar rather than an input (Fig. 3a); that model
    describes an observed slide while the puck moves (data and collocation before it stops), so
    it has no stop clamp.
    """
    mu_bounds, v_bounds = (0.18, 0.6), (0.0, 4.2)
    return SkillSpec(
        name="slide_latent" if latent_friction else "slide",
        inputs=("v0",) if latent_friction else ("mu", "v0"),
        latent=("mu",) if latent_friction else (),
        outputs=("s",),
        bounds={"t": (0.0, v_bounds[1] / (mu_bounds[0] * GRAVITY)), "mu": mu_bounds, "v0": v_bounds},
        initial_position=lambda x: _zeros(x),
        initial_velocity=lambda x: x["v0"][:, None],
        residual=lambda x, s, s_tt: s_tt + x["mu"][:, None] * GRAVITY,
        stop_time=None if latent_friction else (lambda x: x["v0"] / (x["mu"] * GRAVITY)),
        acceleration_scale=GRAVITY, state_scale=1.0,
    )


def throw_spec() -> SkillSpec:
    """Ball in free flight from vertical speed vz0 and horizontal speed vh0; (dz, dh) displacements.

    The domain covers a fall from the highest Bounce drop (7.9 m/s at the wedge, 0.81 s) and the
    rebounds of Ricochet.
    """
    return SkillSpec(
        name="throw", inputs=("vz0", "vh0"), outputs=("dz", "dh"),
        bounds={"t": (0.0, 1.0), "vz0": (-9.0, 6.0), "vh0": (0.0, 7.0)},
        initial_position=lambda x: _zeros(x, 2),
        initial_velocity=lambda x: torch.stack([x["vz0"], x["vh0"]], dim=1),
        residual=lambda x, s, s_tt: s_tt + torch.tensor([GRAVITY, 0.0], dtype=s.dtype),
        acceleration_scale=GRAVITY, state_scale=1.0,
    )


SPEC_FACTORIES: dict[str, Callable[..., SkillSpec]] = {
    "swing": swing_spec,
    "slide": slide_spec,
    "slide_latent": lambda **kw: slide_spec(latent_friction=True, **kw),
    "throw": throw_spec,
}


class SkillPINN(nn.Module):
    """A skill's PINN: ``state(t, inputs)`` with the initial conditions built in.

    :param spec: the skill.
    :param hidden: units per hidden layer.
    :param depth: hidden layers.
    :param latent_init: initial value of every latent parameter (the paper's 0.25).
    """

    def __init__(self, spec: SkillSpec, hidden: int = 10, depth: int = 5, latent_init: float = 0.25):
        super().__init__()
        self.spec = spec
        names = ("t", *spec.inputs)
        self.net = HardConstrainedMLP([spec.bounds[n][0] for n in names], [spec.bounds[n][1] for n in names],
                                      len(spec.outputs), spec.acceleration_scale, hidden, depth)
        self.latent = nn.ParameterDict({name: nn.Parameter(torch.tensor(float(latent_init)))
                                        for name in spec.latent})

    def full_inputs(self, inputs: Inputs) -> Inputs:
        """``inputs`` plus the latent parameters broadcast to its rows."""
        n = len(inputs["t"])
        return {**inputs, **{k: v.expand(n) for k, v in self.latent.items()}}

    def forward(self, inputs: Inputs) -> torch.Tensor:
        """The state (N, K) at ``inputs["t"]`` (stopped skills are clamped at their stop time)."""
        t, params, s0, v0 = self._network_inputs(inputs)
        return self.net(t, params, s0, v0)

    def state_and_rate(self, inputs: Inputs) -> tuple[torch.Tensor, torch.Tensor]:
        """State and its time derivative (forward mode), both (N, K), without a graph.

        After a stop time the state is held, so its rate is zero.
        """
        with torch.no_grad():
            t, params, s0, v0 = self._network_inputs(inputs)
            state, rate = self.net.value_and_rate(t, params, s0, v0)
            if self.spec.stop_time is not None:
                rate = rate * (inputs["t"] <= t)[:, None]
            return state, rate

    def _network_inputs(self, inputs: Inputs) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        inputs = self.full_inputs(inputs)
        t = inputs["t"]
        if self.spec.stop_time is not None:
            t = torch.minimum(t, self.spec.stop_time(inputs))
        params = torch.stack([inputs[name] for name in self.spec.inputs], dim=1)
        return t, params, self.spec.initial_position(inputs), self.spec.initial_velocity(inputs)

    def derivatives(self, inputs: Inputs) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """State, first and second time derivatives (N, K) with a graph (for the physics loss).

        ``inputs["t"]`` must lie inside the domain (before any stop time): the clamp is not
        differentiated through.
        """
        t = inputs["t"].detach().requires_grad_(True)
        s = self({**inputs, "t": t})
        rates, accelerations = [], []
        for k in range(s.shape[1]):
            (s_t,) = torch.autograd.grad(s[:, k].sum(), t, create_graph=True)
            (s_tt,) = torch.autograd.grad(s_t.sum(), t, create_graph=True)
            rates.append(s_t)
            accelerations.append(s_tt)
        return s, torch.stack(rates, dim=1), torch.stack(accelerations, dim=1)

    def residual(self, inputs: Inputs) -> torch.Tensor:
        """The ODE residual at ``inputs`` divided by the skill's acceleration scale."""
        s, _, s_tt = self.derivatives(inputs)
        return self.spec.residual(self.full_inputs(inputs), s, s_tt) / self.spec.acceleration_scale

