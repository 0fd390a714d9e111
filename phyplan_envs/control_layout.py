"""The controls vector: the tool controls every slot carries, the kind of tool that reads each, and
how a task's vector is composed (one block per slot, in slot order, then the task's extra controls).

This is the one module that knows the layout; everything else asks it. A task's vector is
:func:`compose_controls` of its slots and extras (``Task.controls``), :class:`ControlLayout`
(``TaskDescription.layout``) finds the entries and reads a slot's block as :class:`ToolControls`
by name, and the realistic setting asks it which tool control an entry is.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterable, Sequence

import numpy as np

from phyplan_envs.catalog import ToolKind


@dataclasses.dataclass(frozen=True)
class Control:
    """One entry of the continuous ``controls`` vector, in physical units."""

    name: str
    unit: str
    low: float
    high: float
    description: str


@dataclasses.dataclass(frozen=True)
class ToolControl:
    """A control every slot carries, and the kind of tool that reads it (a slot's others are ignored)."""

    control: Control
    reader: ToolKind

    @property
    def name(self) -> str:
        """The control's name within a slot's block (the vector's entry is ``<slot>_<name>``)."""
        return self.control.name


#: Every slot's block of tool controls, in this order (docs/tasks.md section 3.3).
TOOL_CONTROLS: tuple[ToolControl, ...] = (
    ToolControl(Control("wedge_yaw", "rad", -math.pi, math.pi,
                        "wedge yaw omega: a ball falling vertically onto it leaves along (sin omega, -cos omega)"),
                ToolKind.WEDGE),
    ToolControl(Control("pendulum_plane", "rad", -math.pi / 2, 0.0,
                        "swing plane psi: the bob strikes along u = (sin psi, -cos psi)"),
                ToolKind.PENDULUM),
    ToolControl(Control("pendulum_release", "rad", math.pi / 12, math.pi / 2,
                        "release angle theta of the pendulum from vertical, released from rest"),
                ToolKind.PENDULUM),
    ToolControl(Control("bridge_yaw", "rad", -math.pi, math.pi,
                        "bridge yaw: its deck runs along (cos yaw, sin yaw); yaw and yaw + pi are the same placement"),
                ToolKind.BRIDGE),
)
CONTROLS_PER_SLOT = len(TOOL_CONTROLS)


@dataclasses.dataclass(frozen=True)
class ToolControls:
    """One slot's block of tool controls as the tools read them; built by name from :data:`TOOL_CONTROLS`
    (:meth:`ControlLayout.tool_controls`), so the order of these fields does not matter."""

    wedge_yaw: float
    pendulum_plane: float
    pendulum_release: float
    bridge_yaw: float


def compose_controls(slot_names: Iterable[str], extras: Sequence[Control]) -> tuple[Control, ...]:
    """A task's controls vector: every tool control per slot (named ``<slot>_<control>``), then ``extras``."""
    return tuple(dataclasses.replace(tool.control, name=f"{slot}_{tool.name}")
                 for slot in slot_names for tool in TOOL_CONTROLS) + tuple(extras)


def _read_only(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


@dataclasses.dataclass(frozen=True)
class ControlLayout:
    """The layout of a task's ``controls`` vector and its normalisations.

    The vector is one block of ``CONTROLS_PER_SLOT`` tool controls per slot (wedge yaw, pendulum
    plane, pendulum release, bridge yaw: only the chosen tool's are read), then the task's extra
    controls (placements, Bounce's drop height), which every construction uses.

    The maps to the unit cube ``[0, 1]`` and to ``[-1, 1]`` are linear in each control's bounds.
    They broadcast over leading axes; ``indices`` picks the controls the last axis holds (default:
    all of them, in order), e.g. ``layout.from_unit(u, layout.used_by(construction))``.

    :param controls: every entry of the vector, in order.
    :param n_slots: the task's slots (one block each, first).
    :param tool_kinds: the kind of each tool catalog option.
    """

    controls: tuple[Control, ...]
    n_slots: int
    tool_kinds: tuple[ToolKind, ...]

    def __post_init__(self):
        if len(self.controls) < CONTROLS_PER_SLOT * self.n_slots:
            raise ValueError(f"{self.n_slots} slots need {CONTROLS_PER_SLOT * self.n_slots} tool controls, "
                             f"got {len(self.controls)} controls")

    # --- the vector's entries --------------------------------------------------------------------
    @functools.cached_property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.controls)

    @functools.cached_property
    def low(self) -> np.ndarray:
        """Lower bounds (float64, read-only)."""
        return _read_only([c.low for c in self.controls])

    @functools.cached_property
    def high(self) -> np.ndarray:
        """Upper bounds (float64, read-only)."""
        return _read_only([c.high for c in self.controls])

    @functools.cached_property
    def midpoint(self) -> np.ndarray:
        """Every control at mid-range: the value of the controls a construction ignores."""
        return _read_only(0.5 * (self.low + self.high))

    def index(self, name: str) -> int:
        """The position of control ``name`` in the vector."""
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(f"unknown control {name!r}; controls are {list(self.names)}") from None

    def slot_block(self, slot_index: int) -> slice:
        """The entries of slot ``slot_index``'s tool controls."""
        if not 0 <= slot_index < self.n_slots:
            raise ValueError(f"slot index {slot_index!r} is not in 0..{self.n_slots - 1}")
        return slice(CONTROLS_PER_SLOT * slot_index, CONTROLS_PER_SLOT * (slot_index + 1))

    @property
    def extras_block(self) -> slice:
        """The entries of the extra controls (after every slot's block)."""
        return slice(CONTROLS_PER_SLOT * self.n_slots, len(self.controls))

    @property
    def extra_indices(self) -> tuple[int, ...]:
        """The indices of the extra controls, which every construction uses."""
        return tuple(range(len(self.controls))[self.extras_block])

    def tool_controls(self, controls: np.ndarray, slot_index: int) -> ToolControls:
        """Slot ``slot_index``'s block of one controls vector, by name."""
        values = np.asarray(controls, dtype=float)[self.slot_block(slot_index)].tolist()
        return ToolControls(**{tool.name: value for tool, value in zip(TOOL_CONTROLS, values)})

    def extras(self, controls: np.ndarray) -> dict[str, float]:
        """The extra controls of one controls vector, by name (what ``Task.slot_anchor`` reads)."""
        block = self.extras_block
        return dict(zip(self.names[block], np.asarray(controls, dtype=float)[block].tolist()))

    def tool_control(self, index: int) -> tuple[int, ToolControl] | None:
        """``(slot index, tool control)`` of control ``index``; None for an extra control."""
        if not 0 <= index < len(self.controls):
            raise ValueError(f"control index {index!r} is not in 0..{len(self.controls) - 1}")
        if index >= CONTROLS_PER_SLOT * self.n_slots:
            return None
        slot_index, position = divmod(index, CONTROLS_PER_SLOT)
        return slot_index, TOOL_CONTROLS[position]

    def reader(self, index: int) -> tuple[int, ToolKind] | None:
        """``(slot index, tool kind)`` of the tool that reads control ``index``; None for an extra."""
        owner = self.tool_control(index)
        return None if owner is None else (owner[0], owner[1].reader)

    def used_by(self, construction: Sequence[int]) -> tuple[int, ...]:
        """Indices of the controls a construction uses: its tools' and the extras, in vector order.

        :param construction: tool options per slot (material choice indices after them are ignored).
        """
        options = tuple(int(o) for o in construction)
        if len(options) < self.n_slots:
            raise ValueError(f"a construction starts with {self.n_slots} tool options, got {construction!r}")
        for option in options[:self.n_slots]:
            if not 0 <= option < len(self.tool_kinds):
                raise ValueError(f"unknown tool option {option!r}: options are 0..{len(self.tool_kinds) - 1}")
        return tuple(i for i in range(len(self.controls))
                     if (owner := self.reader(i)) is None or self.tool_kinds[options[owner[0]]] is owner[1])

    def fill(self, values, indices: Sequence[int]) -> np.ndarray:
        """Full controls vectors (..., n) with ``values`` (..., len(indices)) at ``indices`` and the
        other controls at mid-range."""
        values = np.asarray(values, dtype=float)
        controls = np.broadcast_to(self.midpoint, values.shape[:-1] + self.midpoint.shape).copy()
        controls[..., list(indices)] = values
        return controls

    # --- normalisations ----------------------------------------------------------------------------
    def _bounds(self, indices: Sequence[int] | None) -> tuple[np.ndarray, np.ndarray]:
        if indices is None:
            return self.low, self.high
        indices = list(indices)
        return self.low[indices], self.high[indices]

    def from_unit(self, unit, indices: Sequence[int] | None = None) -> np.ndarray:
        """Physical values of unit-cube coordinates (0 is a control's lower bound, 1 its upper)."""
        low, high = self._bounds(indices)
        return low + np.asarray(unit, dtype=float) * (high - low)

    def to_unit(self, values, indices: Sequence[int] | None = None) -> np.ndarray:
        """Unit-cube coordinates of physical values (the inverse of :meth:`from_unit`)."""
        low, high = self._bounds(indices)
        return (np.asarray(values, dtype=float) - low) / (high - low)

    def from_signed(self, signed, indices: Sequence[int] | None = None) -> np.ndarray:
        """Physical values of [-1, 1] coordinates (``RescaleAction(env, -1, 1)``'s map)."""
        low, high = self._bounds(indices)
        return low + (np.asarray(signed, dtype=float) + 1.0) / 2.0 * (high - low)

    def to_signed(self, values, indices: Sequence[int] | None = None) -> np.ndarray:
        """[-1, 1] coordinates of physical values (the inverse of :meth:`from_signed`)."""
        low, high = self._bounds(indices)
        return 2.0 * (np.asarray(values, dtype=float) - low) / (high - low) - 1.0
