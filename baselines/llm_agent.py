"""LLM baseline: a chat model proposes the controls of each trial from the task in words and per-trial feedback.

The paper's LLM baseline (Gemini 2.5 Pro, paper section 7 and appendix C), rebuilt over any
OpenAI-compatible chat-completions endpoint (hosted APIs, vLLM, llama.cpp's server, Ollama) with the
official ``openai`` client. One conversation per context:

1. the first message describes the task from its public :class:`TaskDescription` (what the tools do,
   every control with its unit and bounds, the goal, the object's start) and fixes the reply format:
   one JSON object with one number per control;
2. after each trial the agent tells the model how it missed (:func:`miss_report`: GOAL, WRONG HALF,
   LEFT/RIGHT by d m, FELL SHORT/OVERSHOT by d m, measured along the line from the start to the goal)
   and the reward;
3. a reply that cannot be used (no JSON, a missing or unknown name, a value out of bounds) is re-asked
   with the error, up to ``max_reply_retries`` times; then a uniformly random action is played and the
   fallback recorded. Connection errors, timeouts, 429 and 5xx are retried with exponential backoff.

``llm`` plays the task's reference construction (a control selector, as in the paper); ``llm-tools``
also lets the model choose the construction from the tool catalog. Every context's transcript
(messages, replies, errors, fallbacks) is written to
``<transcript_dir>/<llm|llm-tools>/<task>/<context seed>.json``. See ``docs/llm.md``.

Configure through the environment, then run it like any agent::

    export OPENAI_BASE_URL=http://localhost:8000/v1 PHYPLAN_LLM_MODEL=Qwen/Qwen2.5-7B-Instruct
    phyplan-eval --agent llm --task Launch --contexts 20
    python -m baselines.llm_agent --task Bridge --tools   # print the first prompt of a context
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import re
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import openai

import phyplan_envs
from phyplan_agents import (Action, Agent, AgentCapabilities, ConstructionControls, Observation, TaskDescription,
                            context_goal)
from phyplan_agents.eval.results import write_json_atomic
from phyplan_envs.actions import duplicate_tool
from phyplan_envs.catalog import ToolKind, ToolVariant, options_of_kind
from phyplan_envs.wrappers import sample_construction

#: Why the agent cannot run (the leaderboard prints it after "not run: ").
NO_ENDPOINT_REASON = "no LLM endpoint configured"
#: A value this close outside its bounds is a rounding of the bound (1.5708 for pi/2): clipped, not re-asked.
BOUND_TOLERANCE = 1e-3
DEFAULT_OPENAI_URL = "https://api.openai.com/v1"
#: HTTP statuses worth retrying: timeout, conflict, rate limit and server errors (as the openai client does).
_TRANSIENT_STATUSES = (408, 409, 429)


# --- configuration --------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class LLMConfig:
    """Where the model is and how to talk to it; :meth:`from_env` reads every field from the environment
    (``PHYPLAN_LLM_<FIELD>``; model, base_url and api_key also from ``OPENAI_MODEL``, ``OPENAI_BASE_URL``
    and ``OPENAI_API_KEY``)."""

    model: str = ""
    """the model name the endpoint serves, e.g. gpt-4o-mini, Qwen/Qwen2.5-7B-Instruct, llama3.1:8b"""
    base_url: str = ""
    """the endpoint's OpenAI-compatible API root, ending in /v1 (empty: api.openai.com)"""
    api_key: str = ""
    """the API key (local servers that need none accept any value)"""
    temperature: float = 1.0
    """sampling temperature of every request"""
    max_tokens: int | None = None
    """cap on the tokens of one reply (None: the server's default)"""
    timeout: float = 60.0
    """seconds one HTTP request may take before it is abandoned and retried"""
    max_retries: int = 3
    """HTTP retries of one request after a connection error, a timeout, a 429 or a 5xx"""
    retry_backoff_s: float = 1.0
    """wait before the first HTTP retry, doubled after each one (a longer Retry-After header wins)"""
    max_reply_retries: int = 2
    """times an unusable reply is re-asked (with the error) before a random action is played"""
    act_deadline_s: float = 100.0
    """seconds one trial's requests may take in all before the random fallback; keep it under
    phyplan-eval's --trial-timeout (120 s), past which the harness kills the agent and fails the context"""
    transcript_dir: str = "results/transcripts"
    """where every context's conversation is saved, as <dir>/<llm|llm-tools>/<task>/<context seed>.json"""
    choose_tools: bool = False
    """the model also chooses the construction (llm-tools); otherwise it plays the reference construction"""

    def __post_init__(self):
        checks = (
            ("base_url", not self.base_url or self.base_url.startswith(("http://", "https://")),
             "must start with http:// or https:// (e.g. http://localhost:8000/v1)"),
            ("temperature", 0.0 <= self.temperature <= 2.0, "must be in [0, 2]"),
            ("timeout", self.timeout > 0, "must be positive"),
            ("act_deadline_s", self.act_deadline_s > 0, "must be positive"),
            ("retry_backoff_s", self.retry_backoff_s >= 0, "must be >= 0"),
            ("max_retries", _is_count(self.max_retries), "must be a non-negative integer"),
            ("max_reply_retries", _is_count(self.max_reply_retries), "must be a non-negative integer"),
            ("max_tokens", self.max_tokens is None or (_is_count(self.max_tokens) and self.max_tokens > 0),
             "must be a positive integer or None"),
        )
        for field, valid, requirement in checks:
            if not valid:
                raise LLMConfigError(field, f"LLM {field} {requirement}, got {getattr(self, field)!r}")

    @property
    def is_configured(self) -> bool:
        """A model and somewhere to send it: a base URL (local servers) or an API key (api.openai.com)."""
        return bool(self.model) and bool(self.base_url or self.api_key)

    @classmethod
    def from_env(cls, choose_tools: bool = False, environ: Mapping[str, str] = os.environ) -> LLMConfig:
        """The configuration in ``environ``; a value that does not parse is a ``ValueError`` naming the variable."""
        values: dict[str, Any] = {"choose_tools": choose_tools}
        variables: dict[str, str] = {}  # field -> the variable it was read from
        for field in dataclasses.fields(cls):
            if field.name == "choose_tools":  # the variant (llm or llm-tools) decides it, not the environment
                continue
            names = [f"PHYPLAN_LLM_{field.name.upper()}"]
            if field.name in ("model", "base_url", "api_key"):
                names.append(f"OPENAI_{field.name.upper()}")
            name = next((n for n in names if environ.get(n, "").strip()), None)
            if name is not None:
                values[field.name] = _parse_env_value(name, environ[name].strip(), field.type)
                variables[field.name] = name
        try:
            return cls(**values)
        except LLMConfigError as error:
            name = variables[error.field]  # only values read here reach the checks
            raise LLMConfigError(error.field, f"{name}={environ[name].strip()!r}: {error}") from None

    def public_dict(self) -> dict[str, Any]:
        """The configuration without the API key (for transcripts)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if k != "api_key"}


class LLMConfigError(ValueError):
    """A configuration value that cannot work; :attr:`field` names the :class:`LLMConfig` field."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


def _is_count(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _parse_env_value(name: str, raw: str, type_name: str) -> Any:
    try:
        if type_name == "str":
            return raw
        if type_name == "float":
            return float(raw)
        if type_name == "int":
            return int(raw)
        if type_name == "int | None":
            return None if raw.lower() == "none" else int(raw)
    except ValueError:
        raise ValueError(f"{name}={raw!r} is not a valid {type_name}") from None
    raise TypeError(f"no parser for LLMConfig fields of type {type_name}")


def endpoint_availability() -> tuple[bool, str]:
    """The registry's availability check: can the LLM agents run with this process's environment?"""
    try:
        config = LLMConfig.from_env()
    except ValueError as error:
        return False, f"bad LLM configuration: {error}"
    return (True, "") if config.is_configured else (False, NO_ENDPOINT_REASON)


# --- feedback after a trial (docs/algorithms.md section 6) ------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class MissReport:
    """How a trial's outcome p missed the goal g, measured along the line from the start s0 to g.

    :param along_track_m: projection of p - g on the unit vector from s0 to g: < 0 fell short, > 0 overshot.
    :param cross_track_m: the perpendicular component, > 0 left and < 0 right as seen from s0 looking at g.
    :param wrong_half: p lies behind s0 (projection of p - s0 on the s0 -> g direction < 0).
    :param in_goal: p lies inside the goal square.
    """

    along_track_m: float
    cross_track_m: float
    wrong_half: bool
    in_goal: bool

    def text(self) -> str:
        """The feedback labels, e.g. ``"LEFT by 0.042 m, FELL SHORT by 0.130 m"`` or ``"GOAL"``."""
        if self.in_goal:
            return "GOAL"
        labels = ["WRONG HALF"] if self.wrong_half else []
        # A component that rounds to 0.000 m is on target: naming a side for it would mislead.
        if round(abs(self.cross_track_m), 3) > 0:
            side = "LEFT" if self.cross_track_m > 0 else "RIGHT"
            labels.append(f"{side} by {abs(self.cross_track_m):.3f} m")
        if round(abs(self.along_track_m), 3) > 0:
            direction = "OVERSHOT" if self.along_track_m > 0 else "FELL SHORT"
            labels.append(f"{direction} by {abs(self.along_track_m):.3f} m")
        return ", ".join(labels)


def miss_report(start_xy: np.ndarray, goal_xy: np.ndarray, outcome_xy: np.ndarray, goal_half_size: float) -> MissReport:
    """The :class:`MissReport` of an outcome, for a goal square of half side ``goal_half_size``."""
    start_xy, goal_xy, outcome_xy = (np.asarray(v, dtype=float)[:2] for v in (start_xy, goal_xy, outcome_xy))
    distance = float(np.linalg.norm(goal_xy - start_xy))
    if distance < 1e-9:
        raise ValueError(f"the start {start_xy} is the goal {goal_xy}: no direction to measure a miss along")
    towards_goal = (goal_xy - start_xy) / distance
    left_of_track = np.array([-towards_goal[1], towards_goal[0]])  # +90 degrees, z up
    error = outcome_xy - goal_xy
    return MissReport(
        along_track_m=float(error @ towards_goal),
        cross_track_m=float(error @ left_of_track),
        wrong_half=bool((outcome_xy - start_xy) @ towards_goal < 0),
        in_goal=bool(np.all(np.abs(error) <= goal_half_size)),
    )


# --- the task in words --------------------------------------------------------------------------------------
def _xyz(values) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in values) + ")"


def _materials(material) -> str:
    return f"friction {material.friction:g}, restitution {material.restitution:g}"


def describe_tool_kind(task: TaskDescription, kind: ToolKind) -> str:
    """What a tool of one kind is and does, with the catalog's geometry."""
    geometry = task.tool_geometry.get(kind.value, {})
    if kind is ToolKind.PENDULUM:
        return (f"a pendulum whose pivot is {geometry['pivot_height']:g} m above its mount and whose "
                f"{geometry['bob_side']:g} m cubic bob hangs {geometry['length']:g} m below the pivot; released from "
                "rest, the bob strikes the object at the bottom of its arc")
    if kind is ToolKind.WEDGE:
        return (f"a 45-degree wedge: a {geometry['plate_side']:g} m square plate with an incline rising to "
                f"{geometry['top_height']:g} m and a back wall; a ball falling onto the incline bounces off sideways")
    if kind is ToolKind.BRIDGE:
        return (f"a bridge: a deck {geometry['deck_length']:g} m long and {geometry['deck_width']:g} m wide, top at "
                f"z = {geometry['deck_top']:g} m, with side rails, that a sliding puck can cross")
    return "empty (nothing is placed)"


def _variant_parameters(variant: ToolVariant) -> str:
    mass = f"bob mass {variant.bob_mass:g} kg, " if variant.bob_mass is not None else ""
    return f"{mass}{_materials(variant.material)}"


def _describe_fixtures(task: TaskDescription) -> list[str]:
    lines, convex_pieces = [], {}
    for fixture in task.fixtures:
        if fixture.shape == "box":
            centre, half = np.array(fixture.position), np.array(fixture.size)
            extent = ", ".join(f"{axis} from {lo:.3f} to {hi:.3f}"
                               for axis, lo, hi in zip("xyz", centre - half, centre + half))
            lines.append(f"- {fixture.name}: a box with {extent} ({_materials(fixture.material)})")
        elif fixture.shape == "cylinder":
            (x, y, z), (radius, half_height) = fixture.position, fixture.size
            lines.append(f"- {fixture.name}: an upright cylinder of radius {radius:.3f} m centred at "
                         f"({x:.3f}, {y:.3f}), z from {z - half_height:.3f} to {z + half_height:.3f} "
                         f"({_materials(fixture.material)})")
        else:  # convex pieces of one body (e.g. Bridge's platform): one line for the whole body
            convex_pieces.setdefault(fixture.name, []).append(fixture)
    for name, pieces in convex_pieces.items():
        vertices = np.concatenate([np.reshape(p.size, (-1, 3)) + p.position for p in pieces])
        low, high = vertices.min(axis=0), vertices.max(axis=0)
        radii = np.linalg.norm(vertices[:, :2], axis=1)
        lines.append(f"- {name}: a solid of {len(pieces)} convex pieces within x from {low[0]:.3f} to {high[0]:.3f}, "
                     f"y from {low[1]:.3f} to {high[1]:.3f}, z from {low[2]:.3f} to {high[2]:.3f}, at distances "
                     f"{radii.min():.3f} to {radii.max():.3f} m from the origin ({_materials(pieces[0].material)})")
    return lines or ["- nothing but the floor"]


def _describe_control(control) -> str:
    return (f"- {control.name} ({control.unit}, from {control.low:.4f} to {control.high:.4f}): "
            f"{control.description}")


def _example_reply(names: tuple[str, ...]) -> str:
    return "{" + ", ".join(f'"{name}": <number>' for name in names) + "}"


def task_prompt(task: TaskDescription, obs: Observation, trials: int, choose_tools: bool) -> str:
    """The first message of a context: the task, the scene, the tools, the controls, the feedback, the format."""
    thing = task.object.kind
    start = np.asarray(obs["object_start"], dtype=float)
    goal_xy = np.asarray(obs["goal"], dtype=float)
    goal = task.goal
    lines = [
        "You control a robot in a physics simulation (MuJoCo). Units: metres, kilograms, seconds, radians; "
        "z points up and the floor top is z = 0.",
        "",
        f"Task ({task.name}): {task.summary}",
        "",
        "Scene:",
        f"- the {thing} (radius {task.object.radius:g} m, mass {task.object.mass:g} kg, "
        f"{_materials(task.object.material)}) starts at rest with its centre at {_xyz(start)}",
        *_describe_fixtures(task),
        "",
        "Slots (places where a tool can go):",
        *(f"- {slot.name}: {slot.description}" for slot in task.slots),
        "",
    ]
    if choose_tools:
        lines += _tool_choice_section(task)
    else:
        lines += ["Tools (fixed for you):",
                  *_reference_tools(task),
                  "", "Controls you choose:",
                  *(_describe_control(task.controls[i]) for i in ConstructionControls(task).indices), ""]
    outcome = (f"where the {thing} first touches the floor or the goal" if task.airborne else
               f"where the {thing} comes to rest, or where it touches the floor if it falls off")
    lines += [
        f"Goal: a {2 * goal.half_size:g} m x {2 * goal.half_size:g} m "
        f"{'open box' if goal.kind == 'box' else 'flat square'} at z = {goal.height:g}, centred at {_xyz(goal_xy)}. "
        f"A trial succeeds when its outcome p is inside it: x within {goal.half_size:g} m of {goal_xy[0]:.3f} "
        f"and y within {goal.half_size:g} m of {goal_xy[1]:.3f}.",
        f"The outcome of a trial is the xy of {outcome}.",
        f"Reward: R = 1 - |p - g| / |s0 - g| with g the goal centre and s0 = {_xyz(start[:2])} the {thing}'s start "
        "(xy): 1 at the goal centre, 0 as far away as the start, negative further.",
        "",
        f"You have {trials} {'trial' if trials == 1 else 'trials'}. After each one you are told the outcome, the "
        f"reward and how the {thing} missed, measured along the line from s0 to g:",
        "- GOAL: it ended inside the goal;",
        "- WRONG HALF: it ended behind its start, on the side away from the goal;",
        "- LEFT / RIGHT by d m: it ended d metres left / right of that line, looking from s0 towards g;",
        "- FELL SHORT / OVERSHOT by d m: it ended d metres before / beyond the goal along that line.",
        "",
        reply_format(task, choose_tools),
    ]
    return "\n".join(lines)


def _reference_tools(task: TaskDescription) -> list[str]:
    lines = []
    for slot, option in zip(task.slots, task.reference_construction):
        variant = task.tool_catalog[option]
        parameters = f" ({_variant_parameters(variant)})" if variant.kind is not ToolKind.EMPTY else ""
        lines.append(f"- {slot.name} holds tool {option}: {describe_tool_kind(task, variant.kind)}{parameters}")
    return lines


def _tool_choice_section(task: TaskDescription) -> list[str]:
    empty_slots = (0,) * len(task.slots)
    extras = set(task.controls_used_by(empty_slots))
    usage = []  # which controls a tool of each kind uses in each slot, from the description itself
    for kind in (ToolKind.WEDGE, ToolKind.PENDULUM, ToolKind.BRIDGE):
        for index, slot in enumerate(task.slots):
            construction = tuple(options_of_kind(kind)[0] if j == index else 0 for j in range(len(task.slots)))
            names = [task.controls[i].name for i in task.controls_used_by(construction) if i not in extras]
            usage.append(f"- a {kind.value} in {slot.name} uses {' and '.join(names)}")
    lines = ["Tool catalog (you choose one option per slot; each physical tool exists once, so a tool other "
             "than 0 may appear in only one slot):",
             "- tool 0: empty (nothing is placed)"]
    for kind in (ToolKind.WEDGE, ToolKind.PENDULUM, ToolKind.BRIDGE):
        variants = [task.tool_catalog[option] for option in options_of_kind(kind)]
        lines.append(f"- tools {variants[0].option}-{variants[-1].option}: {describe_tool_kind(task, kind)}; "
                     + "; ".join(f"tool {v.option}: {_variant_parameters(v)}" for v in variants))
    lines.append("")
    if task.material_choices:
        lines += ["Material choices (you choose one value of each):",
                  *(f"- {choice.name}: {choice.description}; one of {', '.join(f'{f:g}' for f in choice.frictions)}"
                    for choice in task.material_choices), ""]
    lines += ["Controls (you give exactly the ones your construction uses):",
              *(_describe_control(control) for control in task.controls), "",
              "Controls a construction uses:", *usage,
              *(f"- {task.controls[i].name} is always used" for i in sorted(extras)),
              "- an empty slot (tool 0) uses none", ""]
    return lines


def reply_format(task: TaskDescription, choose_tools: bool) -> str:
    """The reply format the model must follow (stated in the first message and in every re-ask)."""
    if not choose_tools:
        example = _example_reply(ConstructionControls(task).names)
        return ("Reply format: you may reason first, but end your reply with one JSON object that gives one number "
                f"per control, exactly these names: {example}")
    tools = ", ".join(f'"{slot.name}": <tool option>' for slot in task.slots)
    materials = ", ".join(f'"{choice.name}": <value>' for choice in task.material_choices)
    example = f'{{"tools": {{{tools}}}, ' + (f'"materials": {{{materials}}}, ' if materials else "") + \
        '"controls": {"<control name>": <number>, ...}}'
    return ("Reply format: you may reason first, but end your reply with one JSON object that gives the tool option "
            "(an integer) of every slot" + (", the value of every material choice" if materials else "") +
            f" and one number per control your construction uses: {example}")


# --- reading a reply ------------------------------------------------------------------------------------------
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
    if (repeated := duplicate_tool(tuple(options))) is not None:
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


# --- talking to the endpoint ------------------------------------------------------------------------------------
class LLMEndpointError(RuntimeError):
    """The endpoint refused the request for a reason retrying cannot fix (bad key, unknown model, bad URL)."""


class _NoUsableReply(Exception):
    """Every reply was unusable, the endpoint kept failing or the trial's deadline passed: play the fallback."""


def _server_message(error: openai.APIStatusError) -> str:
    """The server's own error message (``{"error": {"message": ...}}``), else the client's summary."""
    if isinstance(error.body, dict) and isinstance(error.body.get("message"), str):
        return error.body["message"]
    return error.message


def _retry_after_s(error: openai.APIStatusError) -> float:
    """The server's requested wait (``retry-after-ms`` or ``retry-after`` in seconds), else 0."""
    for header, seconds_per_unit in (("retry-after-ms", 1e-3), ("retry-after", 1.0)):
        try:
            return float(error.response.headers[header]) * seconds_per_unit
        except (KeyError, ValueError):
            continue
    return 0.0


# --- the agents -------------------------------------------------------------------------------------------------
class LLMAgent(Agent):
    """A chat model proposes the controls of the task's reference construction (the paper's LLM baseline).

    :param config: the endpoint and its settings; ``None`` reads them from the environment
        (:meth:`LLMConfig.from_env`), which is how the harness builds the agent.
    """

    capabilities = AgentCapabilities(chooses_tools=False)
    #: The registry name, also the transcripts' folder.
    variant = "llm"

    def __init__(self, config: LLMConfig | None = None):
        chooses_tools = type(self).capabilities.chooses_tools
        config = LLMConfig.from_env(choose_tools=chooses_tools) if config is None else config
        if config.choose_tools != chooses_tools:
            raise ValueError(f"LLMConfig.choose_tools={config.choose_tools} does not match {type(self).__name__}; "
                             f"use {'LLMToolsAgent' if config.choose_tools else 'LLMAgent'} (or make_llm_agent)")
        if not config.is_configured:
            raise ValueError(f"{NO_ENDPOINT_REASON}: set PHYPLAN_LLM_MODEL (or OPENAI_MODEL) and OPENAI_BASE_URL "
                             "(or OPENAI_API_KEY for api.openai.com)")
        self.config = config
        # The client's own retries are off: ours record every failed attempt and keep the backoff configurable.
        self.client = openai.OpenAI(base_url=config.base_url or DEFAULT_OPENAI_URL,
                                    api_key=config.api_key or "no-key", timeout=config.timeout, max_retries=0)

    # -- the protocol --
    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        self.task = task
        self.rng = np.random.default_rng(seed)
        self.start_xy = np.asarray(obs["object_start"], dtype=float)[:2]
        self.goal_xy = np.asarray(obs["goal"], dtype=float)
        self.trials_played = 0
        self.best_reward = -math.inf
        prompt = task_prompt(task, obs, int(obs["trials_left"][0]), self.config.choose_tools)
        self.messages: list[dict[str, str]] = []
        # Everything goes in user messages: some chat templates (e.g. Gemma's) reject a system role.
        self._say(f"{prompt}\n\nTrial 1: reply with your choice.")
        self.transcript_path = Path(self.config.transcript_dir) / self.variant / task.name / f"{seed}.json"
        self.transcript: dict[str, Any] = {
            "agent": self.variant, "task": task.name, "env_id": task.env_id, "context_seed": seed,
            "goal": self.goal_xy.tolist(), "object_start": self.start_xy.tolist(),
            "config": self.config.public_dict(), "messages": self.messages, "trials": []}
        self._save_transcript()

    def act(self, obs: Observation) -> Action:
        record: dict[str, Any] = {"trial": self.trials_played + 1, "requests": [], "parse_errors": [],
                                  "fallback": None, "action": None}
        self.transcript["trials"].append(record)
        try:
            action = self._ask_for_action(record, deadline=time.monotonic() + self.config.act_deadline_s)
        except _NoUsableReply as why:
            action = self._fallback(record, str(why))
        except LLMEndpointError as error:
            record["error"] = str(error)
            raise
        finally:
            self._save_transcript()
        record["action"] = _jsonable(action)
        return action

    def observe(self, action: Action, reward: float, outcome_xy: np.ndarray, obs: Observation) -> None:
        self.trials_played += 1
        self.best_reward = max(self.best_reward, reward)
        report = miss_report(self.start_xy, self.goal_xy, outcome_xy, self.task.goal.half_size)
        record = self.transcript["trials"][-1]
        played = self._describe_action(action)
        if record["fallback"] is not None:
            played = f"no usable reply ({record['fallback']}), so a random choice was played: {played}"
        feedback = (f"Trial {self.trials_played} result: {played}. The {self.task.object.kind} ended at "
                    f"{_xyz(outcome_xy)}: {report.text()}. Reward {reward:.3f} (best so far {self.best_reward:.3f}).")
        trials_left = int(obs["trials_left"][0])
        if trials_left > 0 and not report.in_goal:
            feedback += (f" {trials_left} {'trial' if trials_left == 1 else 'trials'} left. "
                         f"Trial {self.trials_played + 1}: reply with your choice.")
        record.update(executed=_jsonable(action), reward=float(reward), outcome=np.asarray(outcome_xy).tolist(),
                      feedback=feedback)
        self._say(feedback)
        self._save_transcript()

    # -- replies and actions --
    def _ask_for_action(self, record: dict[str, Any], deadline: float) -> Action:
        """The action of the model's next usable reply; unusable ones are re-asked with their error."""
        for attempt in range(1 + self.config.max_reply_retries):
            reply = self._complete(record, deadline)
            self.messages.append({"role": "assistant", "content": reply})
            try:
                return self._action_from_reply(reply)
            except ReplyError as error:
                record["parse_errors"].append(str(error))
                if attempt < self.config.max_reply_retries:
                    self._say(f"Your reply could not be used: {error}. "
                              f"{reply_format(self.task, self.config.choose_tools)}")
        replies = 1 + self.config.max_reply_retries
        raise _NoUsableReply(f"{replies} {'reply' if replies == 1 else 'replies'} could not be used")

    def _action_from_reply(self, reply: str) -> Action:
        values = last_json_object(reply)
        if not self.config.choose_tools:
            controls = ConstructionControls(self.task)
            return controls.action(parse_controls(values, controls))
        controls = ConstructionControls(self.task, parse_construction(values, self.task))
        return controls.action(parse_controls(values.get("controls"), controls))

    def _fallback(self, record: dict[str, Any], reason: str) -> Action:
        """A uniform random action, as the Random baseline of the same kind would play, recorded with ``reason``."""
        construction = tuple(sample_construction(self.task, self.rng).tolist()) if self.config.choose_tools else None
        record["fallback"] = reason
        return ConstructionControls(self.task, construction).sample(self.rng)

    def _describe_action(self, action: Action) -> str:
        construction = tuple(int(o) for o in action["tools"])
        controls = ConstructionControls(self.task, construction)
        values = ", ".join(f"{name} = {action['controls'][i]:.4f}" for name, i in zip(controls.names, controls.indices))
        if not self.config.choose_tools:
            return values
        n_slots = len(self.task.slots)
        tools = ", ".join(f"{slot.name} = tool {option}" for slot, option in zip(self.task.slots, construction))
        materials = ", ".join(f"{choice.name} = {choice.frictions[index]:g}"
                              for choice, index in zip(self.task.material_choices, construction[n_slots:]))
        return "; ".join(part for part in (tools, materials, values) if part)

    # -- the endpoint --
    def _complete(self, record: dict[str, Any], deadline: float) -> str:
        """The next reply's text, retrying transient HTTP failures with exponential backoff until ``deadline``."""
        optional = {} if self.config.max_tokens is None else {"max_tokens": self.config.max_tokens}
        for attempt in range(1 + self.config.max_retries):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise _NoUsableReply(f"no usable reply within act_deadline_s = {self.config.act_deadline_s:g} s")
            started = time.monotonic()
            request: dict[str, Any] = {"http_attempt": attempt + 1}
            record["requests"].append(request)
            retry_after = 0.0
            try:
                response = self.client.chat.completions.create(
                    model=self.config.model, messages=self.messages, temperature=self.config.temperature,
                    timeout=min(self.config.timeout, remaining), **optional)
            except openai.APIStatusError as error:
                if error.status_code not in _TRANSIENT_STATUSES and error.status_code < 500:
                    raise LLMEndpointError(
                        f"the LLM endpoint {self.config.base_url or DEFAULT_OPENAI_URL} refused the request with "
                        f"HTTP {error.status_code} ({_server_message(error)}); check the model name "
                        f"{self.config.model!r}, the API key and that the base URL ends in /v1") from None
                request["error"] = f"HTTP {error.status_code}: {_server_message(error)}"
                retry_after = _retry_after_s(error)
            except openai.APITimeoutError:
                request["error"] = f"timed out after {min(self.config.timeout, remaining):.3g} s"
            except openai.APIConnectionError as error:
                request["error"] = f"connection failed: {error}"
            except json.JSONDecodeError:  # e.g. a web page: the base URL points at something else than the API
                raise LLMEndpointError(
                    f"the LLM endpoint {self.config.base_url or DEFAULT_OPENAI_URL} answered with something that is "
                    "not JSON; check that the base URL is the OpenAI-compatible API root, ending in /v1") from None
            else:
                choice = response.choices[0] if response.choices else None
                reply = (choice.message.content if choice is not None and choice.message is not None else None) or ""
                usage = response.usage.model_dump() if response.usage is not None else None
                request.update(wall_s=time.monotonic() - started, reply=reply, usage=usage)
                return reply
            request["wall_s"] = time.monotonic() - started
            wait = max(self.config.retry_backoff_s * 2 ** attempt, retry_after)
            if attempt == self.config.max_retries or time.monotonic() + wait >= deadline:
                break
            time.sleep(wait)
        raise _NoUsableReply(f"the endpoint failed {attempt + 1} time(s) in a row; last: {request['error']}")

    # -- the transcript --
    def _say(self, content: str) -> None:
        """Add a user message, merged into the previous one if that is also the user's: some chat templates
        require user and assistant turns to alternate."""
        if self.messages and self.messages[-1]["role"] == "user":
            self.messages[-1]["content"] += "\n\n" + content
        else:
            self.messages.append({"role": "user", "content": content})

    def _save_transcript(self) -> None:
        # After every step, so that a context the harness kills at its deadline still leaves its conversation.
        write_json_atomic(self.transcript_path, self.transcript)


class LLMToolsAgent(LLMAgent):
    """The ``llm-tools`` variant: the model also chooses the construction (tools per slot, material choices)."""

    capabilities = AgentCapabilities(chooses_tools=True)
    variant = "llm-tools"


def make_llm_agent(config: LLMConfig) -> LLMAgent:
    """The agent of ``config``'s variant (``choose_tools`` picks :class:`LLMToolsAgent`)."""
    return (LLMToolsAgent if config.choose_tools else LLMAgent)(config)


def _jsonable(action: Action) -> dict[str, list]:
    return {"tools": np.asarray(action["tools"]).tolist(), "controls": np.asarray(action["controls"]).tolist()}


def main(argv: list[str] | None = None) -> None:
    """Print the first prompt of a context, to see exactly what the model is told."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--task", default="Launch", choices=phyplan_envs.TASK_NAMES)
    parser.add_argument("--tools", action="store_true",
                        help="the llm-tools prompt (the model chooses the construction)")
    parser.add_argument("--context", type=int, default=0, help="context index of the test split (default: 0)")
    args = parser.parse_args(argv)
    env = gym.make(phyplan_envs.TASKS[args.task]().env_id)
    obs, _ = env.reset(options={"goal": context_goal(args.task, "test", args.context)})
    print(task_prompt(env.unwrapped.description, obs, int(obs["trials_left"][0]), choose_tools=args.tools))
    env.close()


if __name__ == "__main__":
    main()
