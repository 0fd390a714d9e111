"""The tool catalog and the materials of every body in the benchmark (docs/tasks.md section 1.4).

A *tool option* is an integer: 0 is "empty", 1-6 the six 45-degree wedges, 7-12 the six
pendulums and 13-18 the six bridges. Each option is one physical tool: a construction that uses
the same option in two slots is impossible.
"""
from __future__ import annotations

import dataclasses
import enum


class ToolKind(str, enum.Enum):
    """The four kinds of tool a slot can hold."""

    EMPTY = "empty"
    WEDGE = "wedge"
    PENDULUM = "pendulum"
    BRIDGE = "bridge"


@dataclasses.dataclass(frozen=True)
class Material:
    """Surface properties of a body; a contact pair takes the mean of its two materials."""

    friction: float
    restitution: float


@dataclasses.dataclass(frozen=True)
class ToolVariant:
    """One entry of the tool catalog with its nominal physical parameters."""

    option: int
    kind: ToolKind
    material: Material
    bob_mass: float | None = None  # pendulums only, kg

    @property
    def name(self) -> str:
        return "empty" if self.kind is ToolKind.EMPTY else f"{self.kind.value}_{self.option}"

    def parameters(self) -> dict[str, float]:
        """The nominal variant parameters, as a perception system and a catalog would report them."""
        params = {"friction": self.material.friction, "restitution": self.material.restitution}
        if self.bob_mass is not None:
            params["bob_mass"] = self.bob_mass
        return params if self.kind is not ToolKind.EMPTY else {}


_WEDGE_RESTITUTIONS = (0.1, 0.2, 0.4, 0.6, 0.8, 0.9)
_PENDULUM_MASS_RESTITUTION = ((2.0, 0.1), (0.5, 0.2), (0.5, 0.4), (0.05, 0.6), (2.0, 0.8), (10.0, 0.9))
_BRIDGE_FRICTIONS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7)


def _build_catalog() -> tuple[ToolVariant, ...]:
    variants = [ToolVariant(0, ToolKind.EMPTY, Material(0.0, 0.0))]
    variants += [ToolVariant(1 + i, ToolKind.WEDGE, Material(0.0, e))
                 for i, e in enumerate(_WEDGE_RESTITUTIONS)]
    variants += [ToolVariant(7 + i, ToolKind.PENDULUM, Material(0.0, e), bob_mass=m)
                 for i, (m, e) in enumerate(_PENDULUM_MASS_RESTITUTION)]
    variants += [ToolVariant(13 + i, ToolKind.BRIDGE, Material(mu, 1.0))
                 for i, mu in enumerate(_BRIDGE_FRICTIONS)]
    return tuple(variants)


TOOL_CATALOG: tuple[ToolVariant, ...] = _build_catalog()
NUM_TOOL_OPTIONS = len(TOOL_CATALOG)  # 19


def tool_variant(option: int) -> ToolVariant:
    """The catalog entry of ``option``; raises ``ValueError`` for an unknown option."""
    if not 0 <= int(option) < NUM_TOOL_OPTIONS:
        raise ValueError(f"unknown tool option {option!r}: options are 0..{NUM_TOOL_OPTIONS - 1}")
    return TOOL_CATALOG[int(option)]


def options_of_kind(kind: ToolKind) -> tuple[int, ...]:
    """Every catalog option of one kind, in catalog order."""
    return tuple(v.option for v in TOOL_CATALOG if v.kind is kind)


# Materials of the scene's fixed bodies and of the moving objects (docs/tasks.md sections 1.6-2).
BALL = Material(friction=0.0, restitution=0.5)
# Ricochet's ball is fully elastic: with e = 0.5 one rebound off a 45-degree incline cannot bring it back
# past the pillar (docs/tasks.md, Ricochet). Its pairs (0.55-1.0) lie in the calibrated range.
RICOCHET_BALL = Material(friction=0.0, restitution=1.0)
PUCK = Material(friction=0.4, restitution=0.5)
PILLAR = Material(friction=0.0, restitution=1.0)
FLOOR = Material(friction=0.5, restitution=0.5)  # only its first contact matters: it ends the trial
GOAL_BOX = Material(friction=0.5, restitution=0.5)
LAUNCH_TABLE = Material(friction=0.0, restitution=0.5)  # Bridge: puck/table pair friction 0.2
PLATFORM = Material(friction=0.2, restitution=0.5)  # Bridge: puck/platform pair friction 0.3
SLIDE_TABLE_FRICTIONS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
