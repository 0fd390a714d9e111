"""The shared tables of every task's documentation page: observation, arguments, info.

A task docstring places ``{observation_space_table}``, ``{arguments_table}`` and ``{info_table}``
where they belong; :func:`render_page` fills them in when the task class is created, as
``action_space_table`` does for the controls. The rows are data here rather than prose in five
docstrings, and ``tests/envs/test_docs.py`` checks them against the env's spaces, its constructor
and the info it returns, so a page cannot drift from the code.

The env is not imported here (it imports the tasks, whose classes are rendered while it loads):
the tests are what tie these rows to it.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from phyplan_envs.task import Task

OBSERVATION_MARKER = "{observation_space_table}"
ARGUMENTS_MARKER = "{arguments_table}"
INFO_MARKER = "{info_table}"


@dataclasses.dataclass(frozen=True)
class ObservationKey:
    """One key of the observation ``Dict``: a float32 ``Box``."""

    key: str
    shape: tuple[int, ...]
    unit: str
    low: str
    high: str
    description: str


@dataclasses.dataclass(frozen=True)
class Argument:
    """One constructor argument of the env (``gym.make(env_id, **kwargs)``)."""

    name: str
    type: str
    default: str  # as Python source; "" for ``task``, whose default is the registered task
    description: str


@dataclasses.dataclass(frozen=True)
class InfoKey:
    """One key of the ``info`` dict that ``reset`` or ``step`` returns."""

    key: str
    type: str
    description: str


OBSERVATION_KEYS: tuple[ObservationKey, ...] = (
    ObservationKey("goal", (2,), "m", "-5", "5", "goal centre (x, y): the context"),
    ObservationKey("object_start", (3,), "m", "-5", "5",
                   "centre (x, y, z) of the ball or puck at rest before a trial"),
    ObservationKey("last_outcome", (2,), "m", "-20", "20",
                   "where the previous trial ended, (x, y); zeros before the first trial"),
    ObservationKey("last_reward", (1,), "-", "-200", "1", "the previous trial's reward; 0 before the first trial"),
    ObservationKey("trials_left", (1,), "trials", "0", "max_trials", "trials left in this context"),
)

ARGUMENTS: tuple[Argument, ...] = (
    Argument("task", "str or Task", "", "the task: a name (set by the registered id) or a ``Task`` instance"),
    Argument("max_trials", "int", "5", "trials per context before the episode truncates (the paper's budget)"),
    Argument("render_mode", "str or None", "None", '``None`` or ``"rgb_array"``: ``render()`` returns an image'),
    Argument("record_trials", "bool", "False",
             "render every trial at ``metadata['render_fps']`` (30) into ``info['frames']``"),
    Argument("width", "int", "480", "rendered image width, pixels"),
    Argument("height", "int", "360", "rendered image height, pixels"),
    Argument("setting", "str", '"ideal"', '``"ideal"`` (exact perception and execution, catalog physics) or '
             '``"realistic"`` (camera perception, actuation noise, per-context physics: docs/realistic.md)'),
    Argument("perception", "str or None", "None", '``"exact"`` or ``"camera"`` (obs and description carry '
             "estimates from an RGB-D camera: docs/perception.md); ``None``: the setting's"),
    Argument("actuation_noise", "float or None", "None", "scale of the execution error (0 off, 1 the default "
             "magnitudes); ``None``: the setting's"),
    Argument("physics_variation", "float or None", "None", "scale of the per-context draw of the true materials "
             "and bob masses (0 off, 1 the default); ``None``: the setting's"),
    Argument("terminate_on_success", "bool", "True", "end the episode at the first success; ``False`` plays all "
             "``max_trials`` trials, as the paper's evaluation does"),
    Argument("image_observations", "bool", "False", 'add the workspace camera\'s frame taken at reset to obs: '
             '``"rgb"`` (480, 640, 3) uint8 and ``"depth"`` (480, 640) float32 m'),
)

RESET_INFO_KEYS: tuple[InfoKey, ...] = (
    InfoKey("goal", "ndarray (2,)", "the context's true goal centre (x, y)"),
)

STEP_INFO_KEYS: tuple[InfoKey, ...] = (
    InfoKey("trial", "int", "number of this trial in the context, from 1"),
    InfoKey("goal", "ndarray (2,)", "the true goal centre (x, y)"),
    InfoKey("outcome", "ndarray (2,)", "where the object ended, (x, y): the p of the reward"),
    InfoKey("success", "bool", "the outcome lies in the goal square"),
    InfoKey("best_reward", "float", "the best reward of the context so far"),
    InfoKey("regret", "float", "1 - best_reward: the benchmark's score after this trial"),
    InfoKey("event", "TrialStatus (a str)", 'how the trial ended: ``"floor"`` or ``"goal"`` (first contact), '
            '``"rest"``, ``"time_cap"`` (4 s), ``"unstable"`` (the simulation diverged, R = 0), ``"invalid"`` '
            '(not simulated)'),
    InfoKey("invalid", "str or None", "why the construction is impossible (a tool in two slots), else None"),
    InfoKey("warnings", "tuple[str, ...]", 'MuJoCo warnings raised in the trial (set when ``"unstable"``)'),
    InfoKey("construction", "tuple[int, ...]", "the tool option of each slot, then the material choices"),
    InfoKey("commanded_controls", "ndarray", "the controls vector as commanded, after clipping to the bounds"),
    InfoKey("executed_controls", "ndarray", "the controls the trial simulated (the commanded ones in the ideal "
            "setting; with actuation noise, what the robot did)"),
    InfoKey("placement_offsets", "ndarray (slots, 2)", "per slot, the (dx, dy) error of a tool whose place is "
            "fixed, m (zeros without actuation noise)"),
    InfoKey("clipped", "dict", "control name -> (given, used) for every control clipped to its bounds"),
    InfoKey("tool_params", "list[dict]", "per slot: option, tool name, true friction, restitution, bob mass, "
            "and the object/tool contact pair's friction and restitution (true values: with physics variation, "
            "the context's)"),
    InfoKey("first_success_trial", "int or None", "the first trial of the context that succeeded, from 1; "
            "None until one has"),
    InfoKey("material_params", "dict", "the chosen material choices' frictions (Slide: ``table_friction``)"),
    InfoKey("object_params", "dict", "the ball's or puck's true mass, friction and restitution"),
    InfoKey("trajectory", "Trajectory", "the object's centre every 10 ms of the trial: ``time`` (n,), "
            "``position`` (n, 3)"),
    InfoKey("sim_time", "float", "simulated seconds from release to the terminal event"),
    InfoKey("frames", "list[ndarray]", "the trial's rendered frames (only with ``record_trials=True``)"),
)

MAKE_AND_SEED = """\
``gym.make("phyplan_envs:phyplan/{name}-v{version}", **kwargs)`` needs no import: Gymnasium imports
``phyplan_envs``, which registers the ids, first. ``env.spec.max_episode_steps`` is ``None`` (no
``TimeLimit`` wrapper): the env counts its own trials and truncates after ``max_trials``.
``reset(seed=s)`` seeds the goal sampler and, in the realistic setting, the context's noise and
physics draws; ``reset(options={{"goal": (x, y)}})`` sets the goal. The same seed and actions give
the same outcomes. Pixels:
``render_mode="rgb_array"`` renders the fixed camera as a (height, width, 3) uint8 image, and
``gymnasium.wrappers.AddRenderObservation`` makes it the observation (or, with
``render_only=False``, the ``"pixels"`` key of the ``Dict``)."""


def _table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> list[str]:
    """A Markdown table's lines; a "|" inside a cell would split its row, so it is refused."""
    for row in rows:
        if any("|" in cell for cell in row):
            raise ValueError(f"a table cell contains '|', which splits the row: {row!r}")
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def observation_space_table() -> list[str]:
    """The Observation Space section's lines."""
    rows = [(f"``{k.key}``", str(k.shape), k.unit, k.low, k.high, k.description) for k in OBSERVATION_KEYS]
    return ["``Dict`` of float32 ``Box`` spaces:", ""] + _table(
        ("Key", "Shape", "Unit", "Min", "Max", "Description"), rows)


def arguments_table(task: "Task") -> list[str]:
    """The Arguments section's lines for ``task``: the table, then making, seeding and pixels."""
    rows = [(f"``{a.name}``", a.type, a.default or f'"{task.name}"', a.description) for a in ARGUMENTS]
    return (_table(("Parameter", "Type", "Default", "Description"), rows) + [""]
            + MAKE_AND_SEED.format(name=task.name, version=task.version).splitlines())


def info_table() -> list[str]:
    """The Info section's lines: the keys of ``reset``'s and ``step``'s info."""
    rows = [(f"``{k.key}``", "reset", k.type, k.description) for k in RESET_INFO_KEYS]
    rows += [(f"``{k.key}``", "step", k.type, k.description) for k in STEP_INFO_KEYS]
    return _table(("Key", "Returned by", "Type", "Meaning"), rows)


def _fill(doc: str, marker: str, lines: list[str]) -> str:
    """Replace the line holding ``marker`` by ``lines``, indented as that line is."""
    if marker not in doc:
        return doc
    head, tail = doc.split(marker, 1)
    indent = head[head.rfind("\n") + 1:]
    return head + lines[0] + "".join("\n" + (indent + line if line else "") for line in lines[1:]) + tail


def render_page(doc: str | None, task: "Task") -> str | None:
    """``doc`` with its table markers filled in for ``task``."""
    if doc is None:
        return None
    doc = _fill(doc, OBSERVATION_MARKER, observation_space_table())
    doc = _fill(doc, ARGUMENTS_MARKER, arguments_table(task))
    return _fill(doc, INFO_MARKER, info_table())
