"""The proxy simulator's public interface: a batch of candidate actions in, outcomes and rewards out."""
from __future__ import annotations

import abc

import numpy as np
import torch

from phyplan_agents.phyplan.proxy.geometry import DTYPE
from phyplan_agents.phyplan.proxy.skill_set import SkillSet
from phyplan_envs.description import TaskDescription, ToolKind, reward

GRAVITY = 9.81
KIND_CODES = {ToolKind.EMPTY: 0, ToolKind.WEDGE: 1, ToolKind.PENDULUM: 2, ToolKind.BRIDGE: 3}


class Proxy(abc.ABC):
    """Batched proxy simulator of one scene (paper eq. 3), built from its public description only.

    ``outcomes(tools, controls)`` predicts, for N candidate actions at once, the object's xy at the
    task's terminal event; ``rewards`` turns them into the task reward. ``tools`` is (N, n_tools)
    integer (tool option per slot, then material-choice indices, as the env's ``action["tools"]``),
    ``controls`` (N, n_controls) in physical units (clipped to their bounds, as the env does).
    Inputs may be numpy arrays or torch tensors; results are numpy float64 arrays.

    A construction that cannot move the object predicts the start (R = 0); one that uses a tool
    twice is invalid and predicts the start too (the env gives R = 0).

    :param description: the task's public description (``env.unwrapped.description``).
    :param skills: the skill models; by default the shipped ones.

    Attributes ``calls`` and ``evaluated`` count the calls and the candidate actions evaluated.
    """

    def __init__(self, description: TaskDescription, skills: SkillSet | None = None):
        self.description = description
        self.skills = skills or SkillSet.load(description.tool_geometry["pendulum"]["length"])
        self.n_tools = len(description.slots) + len(description.material_choices)
        self.n_controls = len(description.controls)
        self.start = torch.tensor(description.object.start, dtype=DTYPE)
        self._control_low = torch.tensor(description.layout.low, dtype=DTYPE)
        self._control_high = torch.tensor(description.layout.high, dtype=DTYPE)
        catalog = sorted(description.tool_catalog, key=lambda v: v.option)
        self.tool_kind = torch.tensor([KIND_CODES[v.kind] for v in catalog])
        self.tool_restitution = torch.tensor([v.material.restitution for v in catalog], dtype=DTYPE)
        self.tool_friction = torch.tensor([v.material.friction for v in catalog], dtype=DTYPE)
        self.tool_bob_mass = torch.tensor([v.bob_mass or 0.0 for v in catalog], dtype=DTYPE)
        self.calls = 0
        self.evaluated = 0

    # --- public API --------------------------------------------------------------------------------
    def outcomes(self, tools, controls, goal=None) -> np.ndarray:
        """Predicted outcome xy (N, 2) of each candidate action.

        :param goal: the goal centre, (2,) or (N, 2); only scenes with a goal box need it (a ball
            can end on its wall), the others ignore it.
        """
        tools_t, controls_t = self._validate(tools, controls)
        goal_t = None if goal is None else torch.tensor(np.array(goal, dtype=float), dtype=DTYPE).expand(len(tools_t), 2)
        with torch.inference_mode():  # no autograd bookkeeping at all: cheaper per op than no_grad
            predicted = self._simulate(tools_t, controls_t, goal_t)
            invalid = torch.as_tensor(self.description.constructions.has_duplicate(tools_t.numpy()))
            predicted = torch.where(invalid[:, None], self.start[:2], predicted)
        self.calls += 1
        self.evaluated += len(tools_t)
        return predicted.numpy()

    def rewards(self, tools, controls, goal) -> np.ndarray:
        """Proxy reward ``1 - ||p - g|| / ||s0 - g||`` (N,) of each candidate for the goal (2,) or (N, 2)."""
        goal = np.broadcast_to(np.asarray(goal, dtype=float), (len(tools), 2))
        predicted = self.outcomes(tools, controls, goal)
        return reward(predicted, goal, self.start[:2].numpy())

    def reset_counters(self) -> None:
        self.calls = 0
        self.evaluated = 0

    # --- for subclasses ----------------------------------------------------------------------------
    @abc.abstractmethod
    def _simulate(self, tools: torch.Tensor, controls: torch.Tensor, goal: torch.Tensor | None) -> torch.Tensor:
        """Outcome xy (N, 2) of valid-shaped candidates (tools (N, n_tools) long, controls clipped)."""

    def control(self, controls: torch.Tensor, name: str) -> torch.Tensor:
        """The column of control ``name`` (e.g. ``"slot1_pendulum_plane"``)."""
        return controls[:, self.description.layout.index(name)]

    def is_kind(self, tools: torch.Tensor, slot: int, kind: ToolKind) -> torch.Tensor:
        """(N,) whether slot ``slot`` (0-based) holds a tool of ``kind``."""
        return self.tool_kind[tools[:, slot]] == KIND_CODES[kind]

    def pair_restitution(self, option: torch.Tensor) -> torch.Tensor:
        """Nominal pair restitution of the object with tool ``option`` (the mean rule)."""
        return 0.5 * (self.tool_restitution[option] + self.description.object.material.restitution)

    def pair_friction(self, friction: torch.Tensor | float) -> torch.Tensor | float:
        """Nominal pair friction of the object with a surface of ``friction`` (the mean rule)."""
        return 0.5 * (friction + self.description.object.material.friction)

    def strike(self, tools: torch.Tensor, controls: torch.Tensor, slot: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
        """Speed (N,) and horizontal direction (N, 2) of the object after the slot's pendulum strikes it.

        Swing skill for the bob speed at the bottom of the arc, collision skill for the transfer;
        zero speed where the slot holds no pendulum.
        """
        name = self.description.slots[slot].name
        option = tools[:, slot]
        plane = self.control(controls, f"{name}_pendulum_plane")
        bob_speed = self.skills.swing.bob_speed(self.control(controls, f"{name}_pendulum_release"))
        speed = self.skills.collision.strike_speed(self.tool_bob_mass[option], self.description.object.mass,
                                                   self.pair_restitution(option), bob_speed)
        speed = torch.where(self.is_kind(tools, slot, ToolKind.PENDULUM), speed, torch.zeros_like(speed))
        return speed, torch.stack([torch.sin(plane), -torch.cos(plane)], dim=1)

    # --- internals ---------------------------------------------------------------------------------
    def _validate(self, tools, controls) -> tuple[torch.Tensor, torch.Tensor]:
        tools_t = torch.as_tensor(np.asarray(tools)).long()
        controls_t = torch.as_tensor(np.asarray(controls, dtype=float), dtype=DTYPE)
        if tools_t.ndim != 2 or tools_t.shape[1] != self.n_tools:
            raise ValueError(f"{self.description.name}: tools must be (N, {self.n_tools}), got {tuple(tools_t.shape)}")
        if controls_t.shape != (len(tools_t), self.n_controls):
            raise ValueError(f"{self.description.name}: controls must be ({len(tools_t)}, {self.n_controls}), "
                             f"got {tuple(controls_t.shape)}")
        n_slots = len(self.description.slots)
        if bool(((tools_t[:, :n_slots] < 0) | (tools_t[:, :n_slots] >= len(self.tool_kind))).any()):
            raise ValueError(f"{self.description.name}: tool options must be in 0..{len(self.tool_kind) - 1}")
        if not bool(torch.isfinite(controls_t).all()):
            raise ValueError(f"{self.description.name}: controls must be finite")
        return tools_t, torch.minimum(torch.maximum(controls_t, self._control_low), self._control_high)
