"""The public description of a task: what a perception system and a tool catalog give an agent.

It holds the scene's geometry, the slots, the tool catalog with nominal variant parameters, the
controls (names, units, bounds), the goal's shape and distribution and the object's nominal model.
It holds nothing an agent could not know: the contact model (how pair parameters are formed and
calibrated), the true parameters of a trial and the MuJoCo model are not in it.
"""
from __future__ import annotations

import dataclasses
from typing import Any

from phyplan_envs import catalog, tools
from phyplan_envs.builder import Fixture
from phyplan_envs.task import CONTROLS_PER_SLOT, TOOL_CONTROL_NAMES, Control, Goal, MaterialChoice, MovingObject, Slot, Task

#: Tool geometry constants every agent may use (docs/tasks.md section 1.5).
TOOL_GEOMETRY: dict[str, dict[str, float]] = {
    "pendulum": {"pivot_height": tools.PENDULUM_PIVOT_HEIGHT, "length": tools.PENDULUM_LENGTH,
                 "bob_side": 2 * tools.BOB_HALF_SIZE},
    "wedge": {"incline_angle": 0.7853981633974483, "plate_side": 2 * tools.WEDGE_HALF_WIDTH,
              "plate_thickness": tools.WEDGE_PLATE_THICKNESS, "incline_half_span": tools.WEDGE_INCLINE_HALF_SPAN,
              "top_height": tools.WEDGE_TOP_HEIGHT},
    "bridge": {"deck_length": 2 * tools.BRIDGE_DECK_HALF_SIZE[0], "deck_width": 2 * tools.BRIDGE_DECK_HALF_SIZE[1],
               "deck_thickness": 2 * tools.BRIDGE_DECK_HALF_SIZE[2], "deck_top": tools.BRIDGE_DECK_TOP},
}

_CONTROLS_OF_KIND = {
    catalog.ToolKind.EMPTY: (),
    catalog.ToolKind.WEDGE: ("wedge_yaw",),
    catalog.ToolKind.PENDULUM: ("pendulum_plane", "pendulum_release"),
    catalog.ToolKind.BRIDGE: ("bridge_yaw",),
}


@dataclasses.dataclass(frozen=True)
class TaskDescription:
    """Everything an agent may know about a task before its first trial."""

    name: str
    env_id: str
    summary: str
    object: MovingObject
    fixtures: tuple[Fixture, ...]
    slots: tuple[Slot, ...]
    tool_catalog: tuple[catalog.ToolVariant, ...]
    material_choices: tuple[MaterialChoice, ...]
    controls: tuple[Control, ...]
    goal: Goal
    airborne: bool
    reference_construction: tuple[int, ...]
    tool_geometry: dict[str, dict[str, float]]

    @property
    def control_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.controls)

    def controls_used_by(self, tool_options: tuple[int, ...]) -> tuple[int, ...]:
        """Indices of the controls that matter for a construction (the chosen tools' and the extras)."""
        used = []
        for slot_index, option in enumerate(tool_options):
            for name in _CONTROLS_OF_KIND[catalog.tool_variant(option).kind]:
                used.append(CONTROLS_PER_SLOT * slot_index + TOOL_CONTROL_NAMES.index(name))
        used += range(CONTROLS_PER_SLOT * len(self.slots), len(self.controls))
        return tuple(used)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (for logs, LLM prompts, other languages)."""
        return dataclasses.asdict(self)


def describe(task: Task, fixtures: tuple[Fixture, ...]) -> TaskDescription:
    """The description of ``task`` whose compiled scene has ``fixtures``."""
    return TaskDescription(
        name=task.name, env_id=task.env_id, summary=task.summary, object=task.object, fixtures=fixtures,
        slots=task.slots, tool_catalog=catalog.TOOL_CATALOG, material_choices=task.material_choices,
        controls=task.controls, goal=task.goal, airborne=task.airborne,
        reference_construction=task.reference_construction, tool_geometry=TOOL_GEOMETRY,
    )
