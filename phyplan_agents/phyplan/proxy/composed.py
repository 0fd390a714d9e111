"""The proxy composed from the scene description: one chain of interactions for every task.

The chain is read off the public :class:`~phyplan_envs.description.TaskDescription` (docs/proxy.md
has the coverage table):

1. **Release** (``description.release``): the pendulum of the striker slot strikes the object at
   rest (swing + collision skills) along u = (sin psi, -cos psi); or the object falls from rest at
   the height its control sets.
2. **A ball** struck on a support (the fixture top under it) rolls without friction until its
   centre passes the top face's edge, then flies (throwing skill) among every fixture, the tools
   standing in the surface slots (a wedge's incline, back wall and plate; a bridge's deck) and the
   goal box, bouncing off each (collision skill), until it first touches the floor or the box.
3. **A puck** slides over supports in stages: on each (a fixture's top, or the deck of a bridge in
   a surface slot, whose rails fold its lateral motion) the sliding skill with that surface's pair
   friction gives where it stops or how fast it is where its centre leaves the surface; it then
   gets on the next surface under its path (a step down of up to :data:`MAX_STEP` is crossed as if
   it slid on) or falls, flying among the scene's shapes to the floor. A struck puck first hops a
   little, friction-free (the strike glide of the collision skill).

A scene the chain cannot model (a puck dropped, or meeting a wedge on its sliding level, a ball in a
task that ends at rest, ...) is refused at construction with one line naming the interaction.
Pendulums standing in surface slots are treated as absent (their bob rarely meets the object).
"""
from __future__ import annotations

import torch

from phyplan_agents.phyplan.proxy.base import GRAVITY, Proxy
from phyplan_agents.phyplan.proxy.flight import fly, floor
from phyplan_agents.phyplan.proxy.geometry import DTYPE, PlacedShape
from phyplan_agents.phyplan.proxy.shapes import bridge_deck_shape, fixture_obstacles, goal_box_walls, wedge_shapes
from phyplan_agents.phyplan.proxy.skill_set import SkillSet
from phyplan_agents.phyplan.proxy.surfaces import ENTRY_TOLERANCE, RailedDeck, SupportTop, support_tops
from phyplan_envs.description import FixedPlace, TaskDescription, ToolKind

#: m: a puck crosses a step down this high from one support to the next as if it slid on (while it
#: hops it gets, on average, the friction impulse per unit time it gets while sliding).
MAX_STEP = 0.012
_LEVEL_TOLERANCE = 1e-3  # m: a surface this little above the sliding level counts as on it


class ComposedProxy(Proxy):
    """The batched proxy of any scene the interaction chain covers (module docstring), built from
    the public description alone; refuses, with a ``ValueError`` naming the interaction, one it does not.
    """

    def __init__(self, description: TaskDescription, skills: SkillSet | None = None):
        super().__init__(description, skills)
        obj, release = description.object, description.release
        strikers = [i for i, s in enumerate(description.slots) if s.kind == "striker"]
        self.surface_slots = [i for i, s in enumerate(description.slots) if s.kind == "surface"]
        self.tops = support_tops(description.fixtures)
        self.deck_slots: list[int] = []  # surface slots whose bridge deck a puck slides on
        if release.kind == "strike":
            if len(strikers) != 1:
                _refuse(f"a strike with {len(strikers)} striker slots (it needs one)")
            self.striker = strikers[0]
        else:
            if release.height_control not in description.control_names:
                _refuse(f"a drop from the height of {release.height_control!r}, which is no control")
            if strikers:
                _refuse(f"a pendulum striking a dropped {obj.kind} (slot {description.slots[strikers[0]].name})")
        # The support the object starts on: the top under its start nearest its underside. The start
        # may be a camera's estimate (mm off in height), so "nearest, within a step" rather than "at".
        start_level = obj.start[2] - obj.half_height
        under = [top for top in self.tops if abs(top.height - start_level) <= MAX_STEP
                 and bool(top.contains(self.start[None, :2], 1e-6)[0])]
        self.start_top = min(under, key=lambda top: abs(top.height - start_level), default=None)
        if obj.kind == "puck":
            self._check_sliding_scene()
        elif not description.airborne:
            _refuse("a ball rolling to rest (the task ends at rest, not at the ball's first landing)")

    # --- construction checks ------------------------------------------------------------------------
    def _check_sliding_scene(self) -> None:
        """A puck: struck on a support; every surface it can meet lies on its sliding level (within
        steps down of :data:`MAX_STEP`), and the tools in the surface slots keep off that level, bar decks."""
        description, obj = self.description, self.description.object
        if description.release.kind == "drop":
            _refuse("a dropped puck (it would land and slide)")
        if self.start_top is None:
            _refuse(f"a puck struck off no support (nothing under its start {obj.start})")
        if description.goal.kind == "box":
            _refuse("a puck meeting the goal box's walls")
        level = self.start_top.height
        for top in self.tops:
            if top.height > level + _LEVEL_TOLERANCE:
                _refuse(f"a puck meeting a fixture's side above its sliding level (fixture {top.names[0]})")
            if top.height < level - MAX_STEP:
                _refuse(f"a puck landing on a lower support (fixture {top.names[0]})")
        kinds = {v.kind for v in description.tool_catalog}
        geometry = description.tool_geometry
        for index in self.surface_slots:
            slot = description.slots[index]
            base = slot.placement.height
            if ToolKind.WEDGE in kinds and base + geometry["wedge"]["top_height"] > level - MAX_STEP:
                _refuse(f"a puck sliding on a wedge incline (slot {slot.name})")
            if ToolKind.BRIDGE in kinds:
                deck = base + geometry["bridge"]["deck_top"]
                if deck > level + _LEVEL_TOLERANCE:
                    _refuse(f"a puck meeting a bridge above its sliding level (slot {slot.name})")
                if deck < level - MAX_STEP:
                    _refuse(f"a puck landing on a bridge deck (slot {slot.name})")
                self.deck_slots.append(index)

    # --- the chain -----------------------------------------------------------------------------------
    def _simulate(self, tools, controls, goal):
        if self.description.object.kind == "puck":
            return self._slide(tools, controls)
        return self._fly_ball(tools, controls, goal)

    def _fly_ball(self, tools: torch.Tensor, controls: torch.Tensor, goal: torch.Tensor | None) -> torch.Tensor:
        n = len(tools)
        position = self.start.expand(n, 3).clone()
        release = self.description.release
        if release.kind == "drop":
            position[:, 2] = self.control(controls, release.height_control)
            velocity = torch.zeros(n, 3, dtype=DTYPE)
            moving = torch.ones(n, dtype=torch.bool)
        else:
            speed, direction = self.strike(tools, controls, self.striker)
            if self.start_top is not None:  # frictionless roll to the top face's edge
                position[:, :2] += self.start_top.exit(position[:, :2], direction)[:, None] * direction
            velocity = torch.cat([speed[:, None] * direction, torch.zeros(n, 1, dtype=DTYPE)], dim=1)
            moving = speed > 0
        outcome = self.start[:2].expand(n, 2).clone()
        rows = torch.nonzero(moving).squeeze(1)
        if len(rows):
            shapes = [s.subset(rows) for s in self.scene_shapes(tools, controls)] + self.terminal_shapes(
                len(rows), None if goal is None else goal[rows])
            outcome[rows] = self._fly(position[rows], velocity[rows], shapes)
        return outcome

    def _slide(self, tools: torch.Tensor, controls: torch.Tensor) -> torch.Tensor:
        n = len(tools)
        speed, heading = self.strike(tools, controls, self.striker)
        half_height = self.description.object.half_height
        tops = [top for top in self.tops if top is self.start_top] + [t for t in self.tops if t is not self.start_top]
        decks = [self.deck(index, tools, controls) for index in self.deck_slots]
        surfaces: list[SupportTop | RailedDeck] = [*tops, *decks]
        frictions = [self.top_friction(top, tools, n) for top in tops] + \
                    [self.pair_friction(self.tool_friction[tools[:, index]]) for index in self.deck_slots]
        heights = torch.tensor([s.height for s in surfaces], dtype=DTYPE)
        by_height = sorted(range(len(surfaces)), key=lambda k: -surfaces[k].height)

        point = self.start[:2].expand(n, 2).clone()
        outcome = point.clone()
        current = torch.zeros(n, dtype=torch.long)  # the start's support
        active = speed > 0
        visited = torch.zeros(n, len(surfaces), dtype=torch.bool)
        falling = torch.zeros(n, dtype=torch.bool)
        fall_position = torch.zeros(n, 3, dtype=DTYPE)
        fall_velocity = torch.zeros(n, 3, dtype=DTYPE)
        for stage in range(len(surfaces)):
            for k, surface in enumerate(surfaces):
                rows = torch.nonzero(active & (current == k)).squeeze(1)
                if len(rows) == 0:
                    continue
                p, u, v = point[rows], heading[rows], speed[rows]
                rail = None
                if isinstance(surface, RailedDeck):
                    length = surface.path_length(p, u, rows)
                    # Each rail hit keeps the lateral speed times the puck/rail restitution (collision skill).
                    rail = self.skills.collision.restitution(
                        self.pair_restitution(tools[rows, self.deck_slots[k - len(tops)]]),
                        v * surface.lateral_heading(u, rows))
                else:
                    length = surface.exit(p, u, 0.0 if stage == 0 else ENTRY_TOLERANCE)
                glide = torch.minimum(self.glide(v), length) if stage == 0 else torch.zeros_like(v)
                stop = self.skills.sliding.stop_distance(frictions[k][rows], v)
                stops = stop < length - glide
                outcome[rows[stops]] = _along(surface, p, u, rows, glide + stop, rail)[0][stops]
                active[rows[stops]] = False
                on = ~stops
                if bool(on.any()):
                    end, turned = _along(surface, p, u, rows, length, rail)
                    ahead = rows[on]
                    point[ahead], heading[ahead] = end[on], turned[on]
                    speed[ahead] = self.skills.sliding.speed_after(frictions[k][ahead], v[on], (length - glide)[on])
                    visited[ahead, k] = True
            # The next surface under each moving puck's path: the highest one it gets on.
            rows = torch.nonzero(active).squeeze(1)
            if len(rows) == 0:
                break
            level = heights[current[rows]]
            following = torch.full((len(rows),), -1, dtype=torch.long)
            for k in by_height:
                surface = surfaces[k]
                reachable = ((following < 0) & ~visited[rows, k] & (surface.height <= level + _LEVEL_TOLERANCE)
                             & (surface.height >= level - MAX_STEP))
                if not bool(reachable.any()):
                    continue
                if isinstance(surface, RailedDeck):
                    enters = surface.enters(point[rows], heading[rows], rows)
                else:
                    enters = surface.contains(point[rows], ENTRY_TOLERANCE)
                following[reachable & enters] = k
            off = following < 0
            dropping = rows[off]
            falling[dropping] = True
            fall_position[dropping] = torch.cat([point[dropping], (level[off] + half_height)[:, None]], dim=1)
            fall_velocity[dropping] = torch.cat([speed[dropping, None] * heading[dropping],
                                                 torch.zeros(len(dropping), 1, dtype=DTYPE)], dim=1)
            active[dropping] = False
            current[rows[~off]] = following[~off]
        rows = torch.nonzero(falling).squeeze(1)
        if len(rows):
            # Among the fixtures only: a puck leaves a support from inside a deck's inflated shape
            # beside it, and the rails and stands that stand there are no shapes of the proxy.
            shapes = fixture_obstacles(self.description.fixtures, len(rows),
                                       self.description.object.material.restitution)
            shapes += self.terminal_shapes(len(rows), None)
            outcome[rows] = self._fly(fall_position[rows], fall_velocity[rows], shapes)
        return outcome

    # --- the scene's pieces ----------------------------------------------------------------------------
    def glide(self, speed: torch.Tensor) -> torch.Tensor:
        """Distance a just-struck puck hops, friction-free, before it slides (collision skill)."""
        return self.skills.collision.strike_glide * speed ** 2

    def top_friction(self, top: SupportTop, tools: torch.Tensor, n: int) -> torch.Tensor:
        """(N,) pair friction of the object on ``top``: its material's, or the candidate's material choice."""
        n_slots = len(self.description.slots)
        for index, choice in enumerate(self.description.material_choices):
            if choice.fixture in top.names:
                options = torch.tensor(choice.frictions, dtype=DTYPE)
                return self.pair_friction(options[tools[:, n_slots + index]])
        return torch.full((n,), self.pair_friction(top.material.friction), dtype=DTYPE)

    def anchor(self, slot_index: int, controls: torch.Tensor) -> torch.Tensor:
        """(N, 3) base point of surface slot ``slot_index`` for each candidate (its declared placement)."""
        placement, n = self.description.slots[slot_index].placement, len(controls)
        if isinstance(placement, FixedPlace):
            return torch.tensor(placement.point, dtype=DTYPE).expand(n, 3)
        radius, angle = (self.control(controls, v) if isinstance(v, str) else torch.full((n,), float(v), dtype=DTYPE)
                         for v in (placement.radius, placement.angle))
        sign = -1.0 if placement.opposite else 1.0
        return torch.stack([sign * radius * torch.cos(angle), sign * radius * torch.sin(angle),
                            torch.full((n,), placement.height, dtype=DTYPE)], dim=1)

    def deck(self, slot_index: int, tools: torch.Tensor, controls: torch.Tensor) -> RailedDeck:
        """The deck of a bridge in surface slot ``slot_index``, per candidate."""
        bridge, name = self.description.tool_geometry["bridge"], self.description.slots[slot_index].name
        anchor = self.anchor(slot_index, controls)
        return RailedDeck(anchor[:, :2], self.control(controls, f"{name}_bridge_yaw"),
                          self.is_kind(tools, slot_index, ToolKind.BRIDGE), bridge["deck_length"] / 2,
                          bridge["deck_width"] / 2 - self.description.object.radius,
                          self.description.slots[slot_index].placement.height + bridge["deck_top"])

    def scene_shapes(self, tools: torch.Tensor, controls: torch.Tensor) -> list[PlacedShape]:
        """Every fixture and every wedge or bridge deck standing in a surface slot (non-terminal shapes)."""
        n, geometry = len(tools), self.description.tool_geometry
        shapes = fixture_obstacles(self.description.fixtures, n, self.description.object.material.restitution)
        for index in self.surface_slots:
            name, option = self.description.slots[index].name, tools[:, index]
            anchor, restitution = self.anchor(index, controls), self.pair_restitution(option)
            shapes += wedge_shapes(geometry["wedge"], anchor, self.control(controls, f"{name}_wedge_yaw"),
                                   self.is_kind(tools, index, ToolKind.WEDGE), restitution)
            shapes.append(bridge_deck_shape(geometry["bridge"], anchor, self.control(controls, f"{name}_bridge_yaw"),
                                            self.is_kind(tools, index, ToolKind.BRIDGE), restitution))
        return shapes

    def terminal_shapes(self, n: int, goal: torch.Tensor | None) -> list[PlacedShape]:
        """The floor, and the goal box's walls where the goal is a box (they end a flight)."""
        shapes = [floor(n)]
        if goal is not None and self.description.goal.kind == "box":
            shapes += goal_box_walls(goal, self.description.goal)
        return shapes

    def _fly(self, position: torch.Tensor, velocity: torch.Tensor, shapes: list[PlacedShape]) -> torch.Tensor:
        return fly(self.skills, position, velocity, shapes, self.description.object.radius, GRAVITY)[0]


def _along(surface: SupportTop | RailedDeck, points: torch.Tensor, headings: torch.Tensor, rows: torch.Tensor,
           distance: torch.Tensor, rail_restitution: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
    """Point and heading after ``distance`` on ``surface``: a straight line on a top, folded between a deck's rails."""
    if isinstance(surface, RailedDeck):
        return surface.advance(points, headings, rows, distance, rail_restitution)
    return points + distance[:, None] * headings, headings


def _refuse(interaction: str) -> None:
    raise ValueError(f"proxy: cannot model {interaction}")
