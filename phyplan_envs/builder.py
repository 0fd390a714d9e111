"""What a task builds its fixtures with: the scene builder and the public record of a fixture.

:class:`SceneBuilder` collects bodies in a PyMJCF model and remembers which geoms the moving object
can touch; a task's ``build_fixtures`` receives one. :class:`Fixture` is a fixed body as a
perception system would report it, the geometry the public description carries. Compiling the
whole scene (tools, goal, object, contact pairs) is :mod:`phyplan_envs.scene`'s job.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from dm_control import mjcf

from phyplan_envs import contacts
from phyplan_envs.catalog import Material
from phyplan_envs.tools import add_geom

FIXTURE_COLOUR = (0.75, 0.72, 0.65, 1.0)


@dataclasses.dataclass(frozen=True)
class Fixture:
    """A fixed body of the scene as a perception system would report it (public geometry)."""

    name: str
    shape: str  # "box", "cylinder" or "convex" (vertices in ``size``)
    position: tuple[float, ...]
    size: tuple[float, ...]  # half sizes (box), (radius, half height) (cylinder)
    material: Material
    terminal: bool  # touching it ends an airborne trial


@dataclasses.dataclass(frozen=True)
class ContactGeom:
    """A geom the object can touch, with the material its pair is formed from."""

    geom: mjcf.Element
    material: Material
    fixture: str | None  # the fixture it belongs to (material choices re-friction a fixture's pairs)
    terminal: bool  # touching it ends the trial
    strikes: bool  # a pendulum's bob: it meets the object's strike face
    impact: bool = False  # its pair uses the stiff contacts.IMPACT class (the object bounces off it)


class SceneBuilder:
    """Collects a task's bodies in a PyMJCF model, remembering which geoms the object can touch."""

    def __init__(self, model_name: str):
        self.arena = mjcf.RootElement(model=model_name)
        for key, value in contacts.PHYSICS_OPTIONS.items():
            setattr(self.arena.option, key, value)
        self.arena.visual.headlight.ambient = [0.4, 0.4, 0.4]
        self.arena.visual.headlight.diffuse = [0.6, 0.6, 0.6]
        offscreen = getattr(self.arena.visual, "global")  # "global" is a Python keyword
        offscreen.offwidth, offscreen.offheight = 1280, 960
        self.fixtures: list[Fixture] = []
        self.contact_geoms: list[ContactGeom] = []

    def add_contact_geom(self, geom: mjcf.Element, material: Material, fixture: str | None = None,
                         terminal: bool = False, strikes: bool = False, impact: bool = False) -> mjcf.Element:
        self.contact_geoms.append(ContactGeom(geom, material, fixture, terminal, strikes, impact))
        return geom

    def add_box(self, name: str, position, half_size, material: Material, terminal: bool = False,
                rgba=FIXTURE_COLOUR) -> mjcf.Element:
        """A fixed box fixture the object collides with."""
        geom = add_geom(self.arena.worldbody, name=name, type="box", pos=list(position),
                        size=list(half_size), rgba=rgba)
        self.fixtures.append(Fixture(name, "box", tuple(position), tuple(half_size), material, terminal))
        return self.add_contact_geom(geom, material, name, terminal)

    def add_cylinder(self, name: str, position, radius: float, half_height: float, material: Material,
                     rgba=FIXTURE_COLOUR) -> mjcf.Element:
        """A fixed vertical cylinder fixture (Bridge's round launch table)."""
        geom = add_geom(self.arena.worldbody, name=name, type="cylinder", pos=list(position),
                        size=[radius, half_height], rgba=rgba)
        self.fixtures.append(Fixture(name, "cylinder", tuple(position), (radius, half_height), material, False))
        return self.add_contact_geom(geom, material, name)

    def add_convex(self, name: str, vertices: np.ndarray, material: Material, fixture: str,
                   rgba=FIXTURE_COLOUR) -> mjcf.Element:
        """A fixed convex polyhedron (the convex hull of ``vertices``), part of fixture ``fixture``."""
        self.arena.asset.add("mesh", name=name, vertex=np.ravel(vertices).tolist())
        geom = add_geom(self.arena.worldbody, name=name, type="mesh", mesh=name, rgba=rgba)
        self.fixtures.append(Fixture(fixture, "convex", (0.0, 0.0, 0.0),
                                     tuple(np.ravel(vertices).round(6).tolist()), material, False))
        return self.add_contact_geom(geom, material, fixture)


def annulus_sector_pieces(inner: float, outer: float, start_angle: float, end_angle: float,
                          bottom: float, top: float, pieces: int) -> list[np.ndarray]:
    """Convex prisms (vertex arrays) that together tile an annular sector (a chord per inner arc)."""
    angles = np.linspace(start_angle, end_angle, pieces + 1)
    prisms = []
    for a0, a1 in zip(angles[:-1], angles[1:]):
        # The outer edge uses the arc's tangent points so that the pieces cover the full radius.
        outer_radius = outer / math.cos((a1 - a0) / 2)
        corners = [(inner * math.cos(a), inner * math.sin(a)) for a in (a0, a1)]
        corners += [(outer_radius * math.cos(a), outer_radius * math.sin(a)) for a in (a1, a0)]
        prisms.append(np.array([[x, y, z] for z in (bottom, top) for x, y in corners]))
    return prisms
