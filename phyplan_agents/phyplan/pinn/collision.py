"""The collision skill: an analytic impulse law with latent parameters estimated from impacts.

Law (not a network): every ball contact of the tasks is frictionless (pair friction 0) and soft
(it lasts a few ms), so an impact is a Newton impulse along the contact normal n:

* one body on a fixed surface: ``v' = v_t + g_t dt - e v_n n``, and the ball leaves from
  ``x + v_t dt + g_t dt^2 / 2`` (it keeps sliding along the surface, pulled by the tangential part
  ``g_t`` of gravity, while the soft contact lasts ``dt``);
* two bodies (a bob of mass M at the bottom of its arc striking an object of mass m at rest):
  momentum ``M v = M V + m u`` and restitution ``u - V = e v`` give ``u = (1 + e) M / (M + m) v``.
  At the bottom of the arc the rod is vertical and the impulse horizontal, so the hinge passes no
  impulse and the bob acts as a free mass.

MuJoCo's soft contacts realise a pair's nominal restitution only approximately and not
instantaneously, so the law's two parameters, the effective restitution ``e(e_nominal, v_n)`` and
the contact duration ``dt(e_nominal, v_n)``, are latent parameters estimated from the skill lab's
head-on impacts (``skill_scenes.record_impacts``): the mean over random sub-step phases per
(contact class, nominal restitution, speed) cell, interpolated bilinearly between cells and held at
the edges. The tasks' contacts come in two calibrated classes (``phyplan_envs.contacts``): the
standard one (about 7.5 ms) and the stiffer impact class of the wedges (about 2 ms, stepped finer),
whose bounces leave from another point with another restitution, so each class has its own tables
and a bounce says which class its surface is (:data:`CONTACT_CLASSES`).

A bob striking a puck on a table also kicks it slightly upwards (the bob's face meets the puck's
rim): the puck hops for a few centimetres and slides further than ``v^2 / (2 mu g)``. The skill
lab's strikes (``skill_scenes.record_strikes``) show the extra distance to be ``c v^2`` with one
constant c for every friction and speed: the third latent parameter, the *strike glide*, a
friction-free distance before the slide.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

#: The contact classes the tables are indexed by: ``contacts.STANDARD`` and ``contacts.IMPACT``.
CONTACT_CLASSES = ("standard", "impact")


class CollisionModel:
    """Effective restitution and contact duration per (contact class, nominal pair restitution, normal speed).

    :param restitution_grid: nominal pair restitutions (ascending).
    :param speed_grid: normal impact speeds, m/s (ascending).
    :param restitution: (C, E, S) effective restitution per contact class of :data:`CONTACT_CLASSES`
        (C = 1: the standard class only, an (E, S) table is taken as that).
    :param duration: (C, E, S) contact duration, s, likewise.
    :param strike_glide: c (s^2/m): a struck puck first glides ``c v^2`` without friction.
    :param source: what the tables were measured with (contact parameters), for provenance.
    """

    def __init__(self, restitution_grid, speed_grid, restitution, duration, strike_glide: float = 0.0,
                 source: dict | None = None):
        self.restitution_grid = torch.as_tensor(restitution_grid, dtype=torch.float64)
        self.speed_grid = torch.as_tensor(speed_grid, dtype=torch.float64)
        self.restitution_table = _per_class(restitution, "restitution")
        self.duration_table = _per_class(duration, "duration")
        expected = (len(self.restitution_grid), len(self.speed_grid))
        for name, table in (("restitution", self.restitution_table), ("duration", self.duration_table)):
            if tuple(table.shape[1:]) != expected:
                raise ValueError(f"the {name} table must be (classes, {expected[0]}, {expected[1]}), "
                                 f"got {tuple(table.shape)}")
        if self.restitution_table.shape[0] != self.duration_table.shape[0]:
            raise ValueError("the restitution and duration tables must cover the same contact classes")
        self.strike_glide = float(strike_glide)
        self.source = source or {}

    @property
    def classes(self) -> tuple[str, ...]:
        """The contact classes the tables cover (a prefix of :data:`CONTACT_CLASSES`)."""
        return CONTACT_CLASSES[:self.restitution_table.shape[0]]

    @classmethod
    def fit(cls, impacts: dict[str, np.ndarray], strikes: dict[str, np.ndarray] | None = None,
            gravity: float = 9.81, source: dict | None = None) -> "CollisionModel":
        """Estimate the tables from ``skill_scenes.record_impacts`` (means per cell; its ``impact``
        column, 0 or 1, names the contact class, absent: standard) and the strike glide from
        ``skill_scenes.record_strikes`` (least squares on the puck's extra slide distance).

        Strikes by bobs lighter than the puck are left out of the glide fit: they hit it several
        times, which no single-impact law describes. ``source`` records the contact parameters the
        data was measured with (the lab's ``contact_source()``), to tell when the tables are stale.
        """
        n = len(impacts["restitution_nominal"])
        contact_class = np.asarray(impacts.get("impact", np.zeros(n)), dtype=int)
        if np.any((contact_class < 0) | (contact_class >= len(CONTACT_CLASSES))):
            raise ValueError(f"impact classes must be 0 (standard) or 1 (impact), got {np.unique(contact_class)}")
        n_classes = int(contact_class.max()) + 1
        e_grid, e_index = np.unique(impacts["restitution_nominal"], return_inverse=True)
        v_grid, v_index = np.unique(impacts["speed_set"], return_inverse=True)
        shape = (n_classes, len(e_grid), len(v_grid))
        cells = (contact_class, e_index, v_index)
        counts = np.zeros(shape)
        np.add.at(counts, cells, 1.0)
        if np.any(counts == 0):
            raise ValueError("the impact dataset must cover every (class, restitution, speed) cell")

        def cell_mean(column: str) -> np.ndarray:
            total = np.zeros(shape)
            np.add.at(total, cells, impacts[column])
            return total / counts

        glide = 0.0
        if strikes is not None:
            rows = (strikes["object"] == 1) & (strikes["bob_mass"] >= 0.5)
            speed = strikes["object_speed"][rows]
            extra = strikes["slide_distance"][rows] - speed ** 2 / (2 * strikes["friction"][rows] * gravity)
            glide = float((extra * speed ** 2).sum() / (speed ** 4).sum())
        return cls(e_grid, v_grid, cell_mean("restitution"), cell_mean("duration"), glide, source=source)

    def restitution(self, nominal: torch.Tensor, normal_speed: torch.Tensor,
                    impact: torch.Tensor | None = None) -> torch.Tensor:
        """Effective restitution of impacts with these nominal pair restitutions and normal speeds;
        ``impact`` (bool, per row) marks the impact-class contacts (``None``: all standard)."""
        return self._interpolate(self.restitution_table, nominal, normal_speed, impact)

    def duration(self, nominal: torch.Tensor, normal_speed: torch.Tensor,
                 impact: torch.Tensor | None = None) -> torch.Tensor:
        """Contact duration (s) of the same impacts."""
        return self._interpolate(self.duration_table, nominal, normal_speed, impact)

    def strike_speed(self, bob_mass: torch.Tensor, object_mass: float, nominal: torch.Tensor,
                     bob_speed: torch.Tensor) -> torch.Tensor:
        """Speed of an object at rest after a bob of ``bob_mass`` hits it centre to centre."""
        e = self.restitution(nominal, bob_speed)
        return (1.0 + e) * bob_mass / (bob_mass + object_mass) * bob_speed

    def bounce(self, position: torch.Tensor, velocity: torch.Tensor, normal: torch.Tensor, nominal: torch.Tensor,
               gravity: float, impact: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Exit position and velocity (N, 3) of a ball hitting a fixed surface with unit ``normal``;
        ``impact`` (bool, per row) marks the surfaces of the impact contact class."""
        v_n = (velocity * normal).sum(dim=1, keepdim=True)
        speed = (-v_n[:, 0]).clamp(min=0.0)
        e = self.restitution(nominal, speed, impact)[:, None]
        dt = self.duration(nominal, speed, impact)[:, None]
        g = torch.zeros_like(velocity)
        g[:, 2] = -gravity
        g_t = g - (g * normal).sum(dim=1, keepdim=True) * normal
        v_t = velocity - v_n * normal
        exit_position = position + v_t * dt + 0.5 * g_t * dt ** 2
        exit_velocity = v_t + g_t * dt - e * v_n * normal
        return exit_position, exit_velocity

    def _interpolate(self, table: torch.Tensor, nominal: torch.Tensor, speed: torch.Tensor,
                     impact: torch.Tensor | None) -> torch.Tensor:
        i, wi = _bracket(self.restitution_grid, nominal)
        j, wj = _bracket(self.speed_grid, speed)
        if impact is None:
            k = torch.zeros_like(i)
        elif bool(impact.any()) and table.shape[0] < 2:
            raise ValueError("this collision model has no impact-class tables (refit it with the skill lab)")
        else:
            k = impact.long()
        return ((1 - wi) * ((1 - wj) * table[k, i, j] + wj * table[k, i, j + 1])
                + wi * ((1 - wj) * table[k, i + 1, j] + wj * table[k, i + 1, j + 1]))

    def to_json(self, path: Path) -> None:
        payload = {"restitution_grid": self.restitution_grid.tolist(), "speed_grid": self.speed_grid.tolist(),
                   "classes": list(self.classes), "restitution": self.restitution_table.tolist(),
                   "duration": self.duration_table.tolist(), "strike_glide": self.strike_glide, "source": self.source}
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(payload, indent=1))

    @classmethod
    def from_json(cls, path: Path) -> "CollisionModel":
        payload = json.loads(Path(path).read_text())
        return cls(payload["restitution_grid"], payload["speed_grid"], payload["restitution"], payload["duration"],
                   payload.get("strike_glide", 0.0), payload.get("source"))


def _per_class(table, name: str) -> torch.Tensor:
    """``table`` as (classes, E, S): an (E, S) table is the standard class's alone."""
    tensor = torch.as_tensor(table, dtype=torch.float64)
    if tensor.dim() == 2:
        tensor = tensor[None]
    if tensor.dim() != 3 or not 1 <= tensor.shape[0] <= len(CONTACT_CLASSES):
        raise ValueError(f"the {name} table must be (E, S) or (classes <= {len(CONTACT_CLASSES)}, E, S), "
                         f"got shape {tuple(tensor.shape)}")
    return tensor


def _bracket(grid: torch.Tensor, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Lower cell index and weight in [0, 1] of ``x`` in ``grid`` (held at the edges)."""
    x = x.to(grid.dtype).clamp(grid[0], grid[-1])
    i = torch.searchsorted(grid, x, right=True).clamp(1, len(grid) - 1) - 1
    return i, (x - grid[i]) / (grid[i + 1] - grid[i])
