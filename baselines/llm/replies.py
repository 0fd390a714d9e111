"""Reading a reply: the last JSON object of the model's text, checked against the task, as an env action.

A reply that cannot be played raises :class:`ReplyError`, whose message is sent back to the model
(the agent re-asks up to ``max_reply_retries`` times).
"""
from __future__ import annotations

import json
import math
import re
from typing import Any

import numpy as np

from phyplan_agents import Action, ConstructionControls, TaskDescription

#: A value this close outside its bounds is a rounding of the bound (1.5708 for pi/2): clipped, not re-asked.
BOUND_TOLERANCE = 1e-3


class ReplyError(ValueError):
    """A reply the agent cannot play; its message is sent back to the model."""


def last_json_object(text: str) -> dict[str, Any]:
    """The last top-level JSON object in ``text`` (reasoning may precede it; ``<think>`` blocks are ignored)."""
    text = re.sub(r"<think>.*?</think>", "", text or "", flags=re.DOTALL)
    decoder, found, position = json.JSONDecoder(), None, 0
    while (start := text.find("{", position)) != -1:
        try:
            value, position = decoder.raw_decode(text, start)
        except json.JSONDecodeError:
            position = start + 1
            continue
        if isinstance(value, dict):
            found = value
    if found is None:
        raise ReplyError("the reply has no JSON object" if text.strip() else "the reply was empty")
    return found


def parse_controls(values: Any, controls: ConstructionControls) -> np.ndarray:
    """The control values of a JSON object with exactly ``controls.names``, each finite and within bounds."""
    if not isinstance(values, dict):
        raise ReplyError(f"the controls must be a JSON object of numbers, got {json.dumps(values)}")
    missing = [name for name in controls.names if name not in values]
    unknown = [name for name in values if name not in controls.names]
    if missing or unknown:
        problems = ([f"missing {', '.join(missing)}"] if missing else []) + \
            ([f"unexpected {', '.join(unknown)}"] if unknown else [])
        raise ReplyError(f"the controls must be exactly {', '.join(controls.names)} ({'; '.join(problems)})")
    numbers = []
    for name, low, high in zip(controls.names, controls.low, controls.high):
        value = values[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ReplyError(f"{name} must be a finite number, got {json.dumps(value)}")
        if not low - BOUND_TOLERANCE <= value <= high + BOUND_TOLERANCE:
            raise ReplyError(f"{name} = {value:g} is outside its bounds [{low:.4f}, {high:.4f}]")
        numbers.append(min(max(float(value), low), high))
    return np.array(numbers)


def parse_construction(reply: dict[str, Any], task: TaskDescription) -> tuple[int, ...]:
    """The construction (tool options per slot, then material indices) of an ``llm-tools`` reply."""
    tools, materials = reply.get("tools"), reply.get("materials", {})
    slot_names = [slot.name for slot in task.slots]
    if not isinstance(tools, dict) or sorted(tools) != sorted(slot_names):
        raise ReplyError('"tools" must be an object giving the tool option of exactly the slots '
                         + ", ".join(slot_names))
    options = []
    for name in slot_names:
        option = tools[name]
        if isinstance(option, bool) or not isinstance(option, int) or not 0 <= option < len(task.tool_catalog):
            raise ReplyError(f"the tool of {name} must be an integer option 0..{len(task.tool_catalog) - 1}, "
                             f"got {json.dumps(option)}")
        options.append(option)
    if (repeated := task.constructions.duplicate(options)) is not None:
        raise ReplyError(f"tool {repeated} is used in two slots, but each physical tool exists once")
    choice_names = [choice.name for choice in task.material_choices]
    if not isinstance(materials, dict) or sorted(materials) != sorted(choice_names):
        raise ReplyError(f'"materials" must be an object giving exactly {", ".join(choice_names)}' if choice_names
                         else 'this task has no material choices: leave "materials" out')
    indices = []
    for choice in task.material_choices:
        value = materials[choice.name]
        matches = [i for i, f in enumerate(choice.frictions)
                   if isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value - f) < 1e-6]
        if not matches:
            raise ReplyError(f"{choice.name} must be one of {', '.join(f'{f:g}' for f in choice.frictions)}, "
                             f"got {json.dumps(value)}")
        indices.append(matches[0])
    return (*options, *indices)


def action_from_reply(reply: str, task: TaskDescription, choose_tools: bool) -> Action:
    """The env action of a reply: the controls of the reference construction (``llm``), or the construction
    the reply chooses and its controls (``llm-tools``)."""
    values = last_json_object(reply)
    if not choose_tools:
        controls = ConstructionControls(task)
        return controls.action(parse_controls(values, controls))
    controls = ConstructionControls(task, parse_construction(values, task))
    return controls.action(parse_controls(values.get("controls"), controls))
