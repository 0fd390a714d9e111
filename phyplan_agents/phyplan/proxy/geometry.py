"""Convex shapes of the public scene geometry and where a flying ball first touches them.

A shape is a convex polytope ``{x : n_i . x <= d_i}`` in its own frame; a placed shape has, per
candidate action, a position, a yaw about the vertical and a "present" flag (a tool that is not in
the candidate's construction is absent). A ball of radius r touches a shape when its centre enters
the polytope with every face pushed out by r (the Minkowski sum with its edges and corners left
sharp: at most r (sqrt(2) - 1) = 8 mm too big there).

The ball's centre flies the parabola of the throwing ODE, ``x(t) = p + v t - g t^2 / 2 z``, so the
time it crosses each face plane is a root of a quadratic: the first root at which the centre enters
its face while inside every other face is the touch. This closed form is only the interaction
logic (which surface comes next, and when); the state there comes from the throwing PINN.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import torch

DTYPE = torch.float64
MIN_FLIGHT_TIME = 1e-4  # s: a root this close to the start is the contact the ball is leaving
INSIDE_TOLERANCE = 1e-6  # m
_EDGE_NEWTON_STEPS = 3
_EDGE_MAX_DELAY = 0.02  # s: a rounded edge is at most r (sqrt(2) - 1) behind the sharp one
_EDGE_TOLERANCE = 1e-3  # m


@dataclasses.dataclass(frozen=True)
class ConvexShape:
    """A convex polytope ``normals @ x <= offsets`` in its own frame (z up).

    ``low``/``high`` (a box) and ``centre``/``radius`` (a sphere) bound it (infinitely for an
    unbounded one, the floor), to skip the exact hit test for balls that cannot reach it;
    ``orthogonal`` says that every two face normals are perpendicular or opposite (a box), which
    makes its projection one sweep.
    """

    normals: torch.Tensor  # (F, 3) unit outward normals
    offsets: torch.Tensor  # (F,)
    low: torch.Tensor  # (3,)
    high: torch.Tensor  # (3,)
    centre: torch.Tensor  # (3,)
    radius: float
    orthogonal: bool

    @functools.cached_property
    def faces(self) -> list[tuple[float, float, float, float]]:
        """(normal x, y, z, offset) of each face as floats: the per-face loop of :func:`_project`
        without unpacking the tensors at every call."""
        return [(*normal, offset) for normal, offset in zip(self.normals.tolist(), self.offsets.tolist())]

    @functools.cached_property
    def normal_rows(self) -> list[np.ndarray]:
        """Each face's normal (3,) as a numpy array, for :func:`_project`."""
        return list(self.normals.numpy())

    @classmethod
    def from_planes(cls, normals: torch.Tensor, offsets: torch.Tensor) -> "ConvexShape":
        """From unit outward normals (F, 3) and offsets (F,); finds its bounding sphere."""
        vertices = _vertices(normals, offsets)
        if len(vertices) < 4:  # unbounded
            low, high = torch.full((3,), -math.inf, dtype=DTYPE), torch.full((3,), math.inf, dtype=DTYPE)
            centre, radius = torch.zeros(3, dtype=DTYPE), math.inf
        else:
            low, high = vertices.min(dim=0).values, vertices.max(dim=0).values
            centre = 0.5 * (low + high)
            radius = float((vertices - centre).norm(dim=1).max())
        cosines = (normals @ normals.T).abs()
        orthogonal = bool(((cosines < 1e-9) | (cosines > 1 - 1e-9)).all())
        return cls(normals, offsets, low, high, centre, radius, orthogonal)

    @classmethod
    def from_faces(cls, faces: list[tuple[tuple[float, float, float], tuple[float, float, float]]]) -> "ConvexShape":
        """From (outward normal, a point on the face) pairs."""
        normals = torch.tensor([n for n, _ in faces], dtype=DTYPE)
        normals = normals / normals.norm(dim=1, keepdim=True)
        points = torch.tensor([p for _, p in faces], dtype=DTYPE)
        return cls.from_planes(normals, (normals * points).sum(dim=1))

    @classmethod
    @functools.lru_cache(maxsize=None)
    def box(cls, half_size: tuple[float, float, float], centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
            ) -> "ConvexShape":
        """An axis-aligned box in its frame."""
        faces = []
        for axis in range(3):
            for sign in (1.0, -1.0):
                normal = [0.0, 0.0, 0.0]
                normal[axis] = sign
                point = list(centre)
                point[axis] += sign * half_size[axis]
                faces.append((tuple(normal), tuple(point)))
        return cls.from_faces(faces)

    @classmethod
    @functools.lru_cache(maxsize=None)
    def cylinder(cls, radius: float, half_height: float, centre: tuple[float, float, float], sides: int = 24
                 ) -> "ConvexShape":
        """A vertical cylinder as the regular prism of ``sides`` faces around it."""
        x, y, z = centre
        faces = [((0.0, 0.0, 1.0), (x, y, z + half_height)), ((0.0, 0.0, -1.0), (x, y, z - half_height))]
        for k in range(sides):
            angle = 2 * math.pi * k / sides
            c, s = math.cos(angle), math.sin(angle)
            faces.append(((c, s, 0.0), (x + radius * c, y + radius * s, z)))
        return cls.from_faces(faces)

    @classmethod
    @functools.lru_cache(maxsize=None)
    def wedge_incline(cls, half_width: float, plate_thickness: float, half_span: float) -> "ConvexShape":
        """The 45-degree incline of a wedge: rising towards +y from y = -s to +s, back face at y = +s."""
        w, t, s = half_width, plate_thickness, half_span
        return cls.from_faces([
            ((0.0, -1.0, 1.0), (0.0, -s, t)),  # the incline
            ((0.0, 1.0, 0.0), (0.0, s, t)),  # the vertical back wall
            ((0.0, 0.0, -1.0), (0.0, 0.0, t)),  # sits on the plate
            ((1.0, 0.0, 0.0), (w, 0.0, t)),
            ((-1.0, 0.0, 0.0), (-w, 0.0, t)),
        ])


@dataclasses.dataclass
class PlacedShape:
    """A shape at a per-candidate pose; ``restitution`` is the nominal pair restitution with the ball,
    ``impact`` whether its pairs use the impact contact class (a wedge's)."""

    shape: ConvexShape
    position: torch.Tensor  # (N, 3)
    yaw: torch.Tensor  # (N,)
    present: torch.Tensor  # (N,) bool
    restitution: torch.Tensor  # (N,)
    terminal: bool = False  # touching it ends the trial (floor, goal box)
    axis_aligned: bool = False  # yaw is 0 for every candidate: its bounding box holds in world axes
    impact: bool = False  # its contacts are of the impact class (the collision skill's second tables)

    def subset(self, rows: torch.Tensor) -> "PlacedShape":
        """The same shape for the candidates ``rows`` only."""
        return PlacedShape(self.shape, self.position[rows], self.yaw[rows], self.present[rows], self.restitution[rows],
                           self.terminal, self.axis_aligned, self.impact)

    def may_touch(self, low: torch.Tensor, high: torch.Tensor, radius: float) -> torch.Tensor:
        """(N,) whether a ball of ``radius`` whose centre stays in the box [low, high] may touch it."""
        if not math.isfinite(self.shape.radius):
            return self.present
        if self.axis_aligned:
            shape_low, shape_high = self.position + self.shape.low, self.position + self.shape.high
            apart = (shape_low - high - radius).clamp(min=0.0) + (low - shape_high - radius).clamp(min=0.0)
            return self.present & (apart.amax(dim=1) <= 0)
        centre = self.position + rotate_z(self.shape.centre.expand(len(self.yaw), 3), self.yaw)
        gap = (centre - centre.clamp(min=low, max=high)).norm(dim=1)
        return self.present & (gap <= self.shape.radius + radius)

    @classmethod
    def fixed(cls, shape: ConvexShape, n: int, restitution: float, position=(0.0, 0.0, 0.0),
              terminal: bool = False) -> "PlacedShape":
        """The same pose for every candidate."""
        return cls(shape, torch.tensor(position, dtype=DTYPE).expand(n, 3), torch.zeros(n, dtype=DTYPE),
                   torch.ones(n, dtype=torch.bool), torch.full((n,), restitution, dtype=DTYPE), terminal,
                   axis_aligned=True)


def _vertices(normals: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
    """Corners of the polytope: intersections of three face planes that satisfy every face."""
    corners = []
    n = len(offsets)
    for i in range(n):
        for j in range(i + 1, n):
            for k in range(j + 1, n):
                matrix = normals[[i, j, k]]
                if abs(float(torch.linalg.det(matrix))) < 1e-9:
                    continue
                point = torch.linalg.solve(matrix, offsets[[i, j, k]])
                if bool((normals @ point <= offsets + 1e-9).all()):
                    corners.append(point)
    return torch.stack(corners) if corners else torch.zeros(0, 3, dtype=DTYPE)


def rotate_z(vectors: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """Rotate (N, 3) vectors by ``angle`` (N,) about the vertical."""
    c, s = torch.cos(angle), torch.sin(angle)
    x, y = vectors[:, 0], vectors[:, 1]
    return torch.stack([c * x - s * y, s * x + c * y, vectors[:, 2]], dim=1)


def first_touch(placed: PlacedShape, position: torch.Tensor, velocity: torch.Tensor, radius: float,
                gravity: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Time of the first touch (inf if none) and the contact normal in world axes, (N,) and (N, 3)."""
    shape = placed.shape
    # An axis-aligned placement has yaw 0 for every candidate: its rotations are the identity.
    p, v = position - placed.position, velocity
    if not placed.axis_aligned:
        p, v = rotate_z(p, -placed.yaw), rotate_z(v, -placed.yaw)
    normals, offsets = shape.normals, shape.offsets + radius
    a = -0.5 * gravity * normals[:, 2]  # (F,)
    b = v @ normals.T  # (N, F)
    c = p @ normals.T - offsets  # (N, F)
    roots = _entering_root(a.expand_as(b), b, c)  # (N, F)
    # The centre at each root, tested against every face: (N, F, 3) @ (3, F).
    t = roots.clamp(min=0.0, max=1e3)[..., None]
    centre = p[:, None, :] + v[:, None, :] * t
    centre[..., 2] -= 0.5 * gravity * t[..., 0] ** 2
    inside = ((centre @ normals.T - offsets) <= INSIDE_TOLERANCE).all(dim=-1)
    valid = torch.isfinite(roots) & (roots > MIN_FLIGHT_TIME) & inside & placed.present[:, None]
    time = torch.where(valid, roots, torch.full_like(roots, math.inf)).min(dim=1).values
    time, normal = _round_edges(shape, p, v, time, radius, gravity)
    return time, normal if placed.axis_aligned else rotate_z(normal, placed.yaw)


def _round_edges(shape: ConvexShape, p: torch.Tensor, v: torch.Tensor, time: torch.Tensor, radius: float,
                 gravity: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Move touches found on the sharp-edged sum to the true (rounded) one; drop those that miss.

    A sharp touch whose centre lies over the touched face (inside every other face's half-space)
    is exact: its normal is that face's. Near an edge, Newton steps in t on
    ``distance(centre(t), polytope) = r``, with the distance and the normal from the centre's
    projection onto the polytope (Dykstra's algorithm), find the later touch of the rounded edge,
    with the normal pointing from the edge to the centre, or find that the ball passes the edge.
    """
    gravity_vector = torch.tensor([0.0, 0.0, -gravity], dtype=DTYPE)
    hit = torch.isfinite(time)
    t = torch.where(hit, time, torch.zeros_like(time))
    centre = p + v * t[:, None] + 0.5 * gravity_vector * t[:, None] ** 2
    excess = centre @ shape.normals.T - shape.offsets  # (N, F): r on the touched face
    normal = shape.normals[excess.argmax(dim=1)]
    near_edge = hit & ((excess > INSIDE_TOLERANCE).sum(dim=1) > 1)
    if not bool(near_edge.any()):
        return time, normal
    rows = torch.nonzero(near_edge).squeeze(1)
    p, v, t = p[rows], v[rows], t[rows]
    for _ in range(_EDGE_NEWTON_STEPS + 1):
        centre = p + v * t[:, None] + 0.5 * gravity_vector * t[:, None] ** 2
        away = centre - _project(shape, centre)
        distance = away.norm(dim=1)
        edge_normal = away / distance.clamp(min=1e-12)[:, None]
        speed_away = (edge_normal * (v + gravity_vector * t[:, None])).sum(dim=1)
        t = t + ((distance - radius) / (-speed_away).clamp(min=1e-3)).clamp(min=0.0, max=_EDGE_MAX_DELAY)
    time, normal = time.clone(), normal.clone()
    time[rows] = torch.where((distance - radius).abs() <= _EDGE_TOLERANCE, t, torch.full_like(t, math.inf))
    normal[rows] = edge_normal
    return time, normal


def _project(shape: ConvexShape, points: torch.Tensor, sweeps: int = 3) -> torch.Tensor:
    """Closest points of the polytope to ``points`` (N, 3): Dykstra's alternating projections."""
    if len(shape.offsets) == 1 or shape.orthogonal:  # one sweep is exact
        excess = (points @ shape.normals.T - shape.offsets).clamp(min=0.0)
        return points - excess @ shape.normals
    # In numpy: the sweeps are many operations on a few rows, where a numpy operation costs a
    # fraction of a torch one. Each face's dot product is summed term by term in x, y, z order, as
    # torch's matrix-vector product of three columns sums it, so the result is torch's to the bit.
    projected = points.numpy()
    corrections = [0.0] * len(shape.faces)
    for _ in range(sweeps):
        for face, (nx, ny, nz, offset) in enumerate(shape.faces):
            shifted = projected + corrections[face]
            excess = np.maximum(shifted[:, 0] * nx + shifted[:, 1] * ny + shifted[:, 2] * nz - offset, 0.0)
            projected = shifted - excess[:, None] * shape.normal_rows[face]
            corrections[face] = shifted - projected
    return torch.from_numpy(projected)


def _entering_root(a: torch.Tensor, b: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
    """The root of ``f = a t^2 + b t + c`` where f falls through zero (NaN if there is none).

    There ``f' = 2 a t + b = -sqrt(b^2 - 4 a c)``, so ``t = (-b - sqrt(D)) / (2 a)`` whatever the
    sign of a; for b < 0 it is computed as ``2 c / (-b + sqrt(D))``, free of cancellation, which
    also covers the linear case (a = 0, falling only if b < 0).
    """
    discriminant = b * b - 4 * a * c
    root = discriminant.clamp(min=0.0).sqrt()
    falling_b = 2 * c / torch.where(b < 0, root - b, torch.ones_like(b))
    rising_b = (-b - root) / torch.where(a != 0, 2 * a, torch.ones_like(a))
    t = torch.where(b < 0, falling_b, torch.where(a != 0, rising_b, torch.full_like(b, math.nan)))
    return torch.where(discriminant < 0, torch.full_like(t, math.nan), t)
