"""Support surfaces of the public scene: the flat top faces a puck slides on and a struck ball rolls off.

Every fixture's top face is a support (a box's rectangle, a cylinder's circle, a convex piece's
top polygon). Pieces of the same material whose top faces lie at the same height and share an edge
are one support (a platform made of many convex pieces is one sliding stage). A bridge standing
in a surface slot is a support too: its deck, between rails that keep a puck on it
(:class:`RailedDeck`, from the bridge tool's geometry).

Each support answers, for a batch of points moving in straight lines along unit headings: whether
the object gets on it there (its centre over the face, within a tolerance), how far it can go
before its centre leaves the face, and where it is (and which way it heads) after a distance.
"""
from __future__ import annotations

import abc
import dataclasses
import math

import numpy as np
import torch
from scipy.spatial import ConvexHull

from phyplan_agents.phyplan.proxy.geometry import DTYPE, rotate_z
from phyplan_envs.description import Fixture, Material

ENTRY_TOLERANCE = 0.01  # m: a support's edge may lie this far beyond the point where the last one ends
_SHARED = 1e-5  # m: vertices this close are one (fixture vertices are published rounded to 1e-6)
_HEIGHT_TOLERANCE = 1e-6


def _ray_exit_circle(origin: torch.Tensor, direction: torch.Tensor, centre: torch.Tensor, radius: float
                     ) -> torch.Tensor:
    """Distance along unit ``direction`` from ``origin`` (inside) to the circle of ``radius`` about ``centre``."""
    relative = origin - centre
    along = (relative * direction).sum(dim=1)
    return -along + (along ** 2 - (relative ** 2).sum(dim=1) + radius ** 2).clamp(min=0.0).sqrt()


class SupportTop(abc.ABC):
    """A flat top face (union of pieces) at ``height``, of ``material``, made by the fixtures ``names``."""

    def __init__(self, names: tuple[str, ...], height: float, material: Material):
        self.names, self.height, self.material = names, height, material

    @abc.abstractmethod
    def contains(self, points: torch.Tensor, tolerance: float) -> torch.Tensor:
        """(N,) whether each point (N, 2) lies over the face or within ``tolerance`` of it."""

    @abc.abstractmethod
    def exit(self, points: torch.Tensor, directions: torch.Tensor, tolerance: float = 0.0) -> torch.Tensor:
        """(N,) distance along each unit direction from each point (on the face, or within ``tolerance``
        of it) to where it leaves the face."""


class CircleTop(SupportTop):
    """A cylinder's top: a disc."""

    def __init__(self, fixture: Fixture):
        super().__init__((fixture.name,), fixture_top_height(fixture), fixture.material)
        self.centre = torch.tensor(fixture.position[:2], dtype=DTYPE)
        self.radius = float(fixture.size[0])

    def contains(self, points, tolerance):
        return (points - self.centre).norm(dim=1) <= self.radius + tolerance

    def exit(self, points, directions, tolerance=0.0):
        return _ray_exit_circle(points, directions, self.centre, self.radius)


class PolygonTop(SupportTop):
    """Convex polygons side by side (a box's rectangle, the top faces of adjacent convex pieces)."""

    def __init__(self, names: tuple[str, ...], height: float, material: Material, polygons: list[np.ndarray]):
        super().__init__(names, height, material)
        # Every polygon's edges as half-planes n . x <= d, padded to the same count with never-binding ones.
        planes = [self._half_planes(corners) for corners in polygons]
        edges = max(len(p) for p in planes)
        padded = np.zeros((len(planes), edges, 3))
        padded[:, :, 2] = 1e9
        for index, p in enumerate(planes):
            padded[index, :len(p)] = p
        self.normals = torch.tensor(padded[:, :, :2], dtype=DTYPE)  # (P, E, 2)
        self.offsets = torch.tensor(padded[:, :, 2], dtype=DTYPE)  # (P, E)

    @staticmethod
    def _half_planes(corners: np.ndarray) -> np.ndarray:
        hull = ConvexHull(corners)
        return np.column_stack([hull.equations[:, :2], -hull.equations[:, 2]])

    def _excess(self, points: torch.Tensor) -> torch.Tensor:
        """(N, P) how far each point lies outside each polygon (<= 0 inside)."""
        return (torch.einsum("nd,ped->npe", points, self.normals) - self.offsets).amax(dim=2)

    def contains(self, points, tolerance):
        return (self._excess(points) <= tolerance).any(dim=1)

    def exit(self, points, directions, tolerance=0.0):
        # Walk from polygon to polygon: at each step the farthest exit among the polygons that hold
        # the point (at a shared edge the one it leaves gives 0, the one it enters the rest).
        rate = torch.einsum("nd,ped->npe", directions, self.normals)  # (N, P, E)
        total = torch.zeros(len(points), dtype=DTYPE)
        point, holds = points, max(tolerance, _SHARED)
        for _ in range(self.normals.shape[0]):
            gap = self.offsets - torch.einsum("nd,ped->npe", point, self.normals)
            steps = torch.where(rate > 1e-12, gap / rate.clamp(min=1e-12), torch.full_like(gap, math.inf))
            exits = steps.amin(dim=2).clamp(min=0.0)  # (N, P)
            holding = (-gap).amax(dim=2) <= holds
            step = torch.where(holding, exits, torch.zeros_like(exits)).amax(dim=1)
            step = torch.where(torch.isfinite(step), step, torch.zeros_like(step))
            if not bool((step > _SHARED).any()):
                break
            total = total + step
            point, holds = point + step[:, None] * directions, _SHARED
        return total


def fixture_top_polygon(fixture: Fixture) -> np.ndarray | None:
    """The corners (K, 2) of a box's or convex piece's top face (None for a cylinder)."""
    if fixture.shape == "box":
        (x, y, _), (hx, hy, _) = fixture.position, fixture.size
        return np.array([(x - hx, y - hy), (x + hx, y - hy), (x + hx, y + hy), (x - hx, y + hy)])
    vertices = np.reshape(fixture.size, (-1, 3))
    return vertices[vertices[:, 2] >= vertices[:, 2].max() - _HEIGHT_TOLERANCE, :2]


def fixture_top_height(fixture: Fixture) -> float:
    """z of a fixture's top face."""
    if fixture.shape == "box":
        return fixture.position[2] + fixture.size[2]
    if fixture.shape == "cylinder":
        return fixture.position[2] + fixture.size[1]
    return float(np.reshape(fixture.size, (-1, 3))[:, 2].max())


def support_tops(fixtures: tuple[Fixture, ...]) -> list[SupportTop]:
    """Every fixture's top face, adjacent same-material same-height polygons merged into one support."""
    tops: list[SupportTop] = []
    polygons = []  # (fixture, height, corners) of the polygonal tops
    for fixture in fixtures:
        if fixture.shape == "cylinder":
            tops.append(CircleTop(fixture))
        elif fixture.shape in ("box", "convex"):
            polygons.append((fixture, fixture_top_height(fixture), fixture_top_polygon(fixture)))
        else:
            raise ValueError(f"proxy: cannot model a {fixture.shape} fixture ({fixture.name})")
    # Union-find over polygons that share an edge (two corners), a material and a height.
    group = list(range(len(polygons)))

    def root(i: int) -> int:
        while group[i] != i:
            i = group[i]
        return i

    for i, (fi, hi, ci) in enumerate(polygons):
        for j in range(i):
            fj, hj, cj = polygons[j]
            if fi.material != fj.material or abs(hi - hj) > _HEIGHT_TOLERANCE:
                continue
            shared = (np.linalg.norm(ci[:, None, :] - cj[None, :, :], axis=2) <= _SHARED).any(axis=1).sum()
            if shared >= 2:
                group[root(i)] = root(j)
    members: dict[int, list[int]] = {}
    for i in range(len(polygons)):
        members.setdefault(root(i), []).append(i)
    for indices in members.values():
        fixture, height, _ = polygons[indices[0]]
        names = tuple(dict.fromkeys(polygons[i][0].name for i in indices))
        tops.append(PolygonTop(names, height, fixture.material, [polygons[i][2] for i in indices]))
    return tops


@dataclasses.dataclass
class RailedDeck:
    """A bridge's deck standing in a surface slot, per candidate: rails keep the object on it.

    In the deck's frame (x along the deck; the deck is symmetric, so a path is looked at from the
    end it enters, travelling towards +x) the centre stays within ``lane`` of the axis: lateral
    motion folds between the rails, and each rail hit keeps ``rail_restitution`` of the lateral
    speed.

    :param centre: (N, 2) the deck's centre; ``yaw`` (N,) its direction; ``present`` (N,) whether
        the candidate's slot holds a bridge.
    """

    centre: torch.Tensor
    yaw: torch.Tensor
    present: torch.Tensor
    half_length: float
    lane: float
    height: float

    def _to_deck(self, vectors: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
        return rotate_z(torch.cat([vectors, torch.zeros(len(vectors), 1, dtype=DTYPE)], dim=1), -self.yaw[rows])[:, :2]

    def _from_deck(self, vectors: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
        return rotate_z(torch.cat([vectors, torch.zeros(len(vectors), 1, dtype=DTYPE)], dim=1), self.yaw[rows])[:, :2]

    def local(self, points: torch.Tensor, headings: torch.Tensor, rows: torch.Tensor
              ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Entry point and heading in the deck frame seen from the entry end, and that end's sign (N,)."""
        point = self._to_deck(points - self.centre[rows], rows)
        heading = self._to_deck(headings, rows)
        sign = torch.where(heading[:, 0] < 0, -1.0, 1.0).to(DTYPE)
        return sign[:, None] * point, sign[:, None] * heading, sign

    def enters(self, points: torch.Tensor, headings: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
        """(n,) whether the object at ``points`` heading along ``headings`` gets on the deck, between its rails."""
        point, heading, _ = self.local(points, headings, rows)
        return (self.present[rows] & (point[:, 1].abs() <= self.lane)
                & (point[:, 0] >= -self.half_length - ENTRY_TOLERANCE) & (point[:, 0] < self.half_length)
                & (heading[:, 0] > 1e-3))

    def path_length(self, points: torch.Tensor, headings: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
        """(n,) the distance travelled until the deck's far end."""
        point, heading, _ = self.local(points, headings, rows)
        return (self.half_length - point[:, 0]).clamp(min=0.0) / heading[:, 0].clamp(min=1e-3)

    def advance(self, points: torch.Tensor, headings: torch.Tensor, rows: torch.Tensor, distance: torch.Tensor,
                rail_restitution: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """World point and heading after ``distance`` along the (rail-folded) deck path."""
        point, heading, sign = self.local(points, headings, rows)
        lateral, rail_hits = self._fold(point[:, 1] + distance * heading[:, 1])
        moved = torch.stack([point[:, 0] + distance * heading[:, 0], lateral], dim=1)
        mirrored = torch.where(torch.remainder(rail_hits, 2) == 1, -1.0, 1.0)
        turned = torch.stack([heading[:, 0], mirrored * rail_restitution ** rail_hits * heading[:, 1]], dim=1)
        turned = turned / turned.norm(dim=1, keepdim=True)
        return (self._from_deck(sign[:, None] * moved, rows) + self.centre[rows],
                self._from_deck(sign[:, None] * turned, rows))

    def lateral_heading(self, headings: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
        """(n,) the absolute lateral part of each unit heading in the deck frame."""
        return self._to_deck(headings, rows)[:, 1].abs()

    def _fold(self, lateral: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Fold an unobstructed lateral offset between the rails; also how many rail hits that took.

        The fold is that of elastic hits; the heading's loss of lateral speed is applied apart.
        """
        lane = self.lane
        shifted = lateral + lane
        bounces = torch.floor(shifted / (2 * lane))
        within = shifted - 2 * lane * bounces
        odd = torch.remainder(bounces, 2) == 1
        return torch.where(odd, 2 * lane - within, within) - lane, bounces.abs()
