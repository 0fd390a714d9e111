"""The skill models as the proxy queries them: batched, float64, no autograd graph.

Each wrapper turns a trained PINN into the few questions the interaction logic asks: how fast is
the bob at the bottom of its arc, how far does a puck slide and how fast is it after a given
distance, where is a ball after a given flight time. Velocities are the PINNs' time derivatives
(forward-mode autograd in t).
"""
from __future__ import annotations

import dataclasses
import math

import torch

from phyplan_agents.phyplan.pinn import CollisionModel, SkillPINN, load_collision_model, load_skill
from phyplan_agents.phyplan.pinn.skill_models import GRAVITY

_BISECTION_STEPS = 40
_NEWTON_STEPS = 2


class PendulumSwing:
    """Bob speed at the bottom of the arc after a release from rest, from the swinging PINN.

    Every release is from rest (omega0 = 0), so the answer depends on the release angle only: it
    is computed once, on ``points`` release angles (bisection of theta(t) = 0 on the PINN, then
    the PINN's omega there), and linearly interpolated per query.

    :param pinn: the trained swinging PINN.
    :param length: pivot-to-bob-centre length L (the bob speed is L |omega|).
    :param points: release angles in the table.
    """

    def __init__(self, pinn: SkillPINN, length: float, points: int = 1025):
        low, high = math.pi / 48, min(pinn.spec.bounds["theta0"][1], math.pi / 2 + 0.05)
        self.release_grid = torch.linspace(low, high, points, dtype=torch.float64)
        zeros = torch.zeros_like(self.release_grid)
        early, late = zeros.clone(), torch.full_like(zeros, pinn.spec.bounds["t"][1])
        with torch.no_grad():
            for _ in range(_BISECTION_STEPS):
                middle = 0.5 * (early + late)
                above = pinn({"t": middle, "theta0": self.release_grid, "omega0": zeros})[:, 0] > 0
                early, late = torch.where(above, middle, early), torch.where(above, late, middle)
        _, omega = pinn.state_and_rate({"t": 0.5 * (early + late), "theta0": self.release_grid, "omega0": zeros})
        self.speed_grid = length * omega[:, 0].abs()

    def bob_speed(self, release: torch.Tensor) -> torch.Tensor:
        """Bob speed (m/s) at the bottom of the arc for each release angle (rad from vertical)."""
        grid = self.release_grid
        position = (release.clamp(grid[0], grid[-1]) - grid[0]) / (grid[1] - grid[0])
        index = position.floor().long().clamp(max=len(grid) - 2)
        weight = position - index
        return (1 - weight) * self.speed_grid[index] + weight * self.speed_grid[index + 1]


class Sliding:
    """Distances and speeds of a sliding puck, from the sliding PINN (clamped at its stop time)."""

    def __init__(self, pinn: SkillPINN):
        self.pinn = pinn

    def stop_distance(self, friction: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
        """How far a puck starting at ``speed`` slides before it stops."""
        with torch.no_grad():
            stop_time = speed / (friction * GRAVITY)
            return self.pinn({"t": stop_time, "mu": friction, "v0": speed})[:, 0]

    def speed_after(self, friction: torch.Tensor, speed: torch.Tensor, distance: torch.Tensor) -> torch.Tensor:
        """Speed after sliding ``distance`` (rows that stop before must be excluded by the caller).

        Newton on s(t) = distance, started at the constant-deceleration time.
        """
        deceleration = friction * GRAVITY
        discriminant = (speed ** 2 - 2 * deceleration * distance).clamp(min=0.0)
        t = (speed - discriminant.sqrt()) / deceleration
        for _ in range(_NEWTON_STEPS):
            s, rate = self.pinn.state_and_rate({"t": t, "mu": friction, "v0": speed})
            t = (t - (s[:, 0] - distance) / rate[:, 0].clamp(min=1e-3)).clamp(min=0.0)
        _, rate = self.pinn.state_and_rate({"t": t, "mu": friction, "v0": speed})
        return rate[:, 0].clamp(min=0.0)


class Flight:
    """Ball (or puck) positions and velocities in free flight, from the throwing PINN.

    Flights longer than the PINN's time domain are chained: the state at the end of the domain
    is the initial state of the next piece.
    """

    def __init__(self, pinn: SkillPINN):
        self.pinn = pinn
        self.max_time = pinn.spec.bounds["t"][1]

    def advance(self, position: torch.Tensor, velocity: torch.Tensor, duration: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """State (N, 3) after flying ``duration`` (N,) seconds from ``position``, ``velocity``."""
        remaining = duration.clone()
        while True:
            step = remaining.clamp(max=self.max_time)
            horizontal_speed = velocity[:, :2].norm(dim=1)
            heading = torch.where(horizontal_speed[:, None] > 0, velocity[:, :2] / horizontal_speed.clamp(min=1e-12)[:, None],
                                  torch.tensor([1.0, 0.0], dtype=velocity.dtype))
            state, rate = self.pinn.state_and_rate({"t": step, "vz0": velocity[:, 2], "vh0": horizontal_speed})
            position = position + torch.cat([heading * state[:, 1:2], state[:, 0:1]], dim=1)
            velocity = torch.cat([heading * rate[:, 1:2], rate[:, 0:1]], dim=1)
            remaining = remaining - step
            if not bool((remaining > 0).any()):
                return position, velocity


@dataclasses.dataclass
class SkillSet:
    """Everything a proxy simulates with: the three PINN skills and the collision model."""

    swing: PendulumSwing
    sliding: Sliding
    flight: Flight
    collision: CollisionModel

    @classmethod
    def load(cls, pendulum_length: float, weights_dir=None) -> "SkillSet":
        """The shipped (or ``weights_dir``'s) trained skills."""
        kwargs = {} if weights_dir is None else {"weights_dir": weights_dir}
        return cls(PendulumSwing(load_skill("swing", **kwargs), pendulum_length),
                   Sliding(load_skill("slide", **kwargs)), Flight(load_skill("throw", **kwargs)),
                   load_collision_model(**kwargs))
