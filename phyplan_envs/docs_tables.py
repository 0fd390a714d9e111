"""The shared parts of every task's documentation page: tables (tools, observation, arguments, info)
and the rules every task shares (actions, success, episode end).

A task docstring places ``{tool_table}``, ``{success_rule}``, ``{observation_space_table}``,
``{episode_end}``, ``{info_table}`` and ``{arguments_table}`` where they belong; :func:`render_page`
fills them in when the task class is created, as ``action_space_table`` does for the controls. The
rows are data here rather than prose in five docstrings, and ``tests/envs/test_docs.py`` checks them
against the catalog, the env's spaces, its constructor and the info it returns, so a page cannot
drift from the code.

The env is not imported here (it imports the tasks, whose classes are rendered while it loads):
the tests are what tie these rows to it.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from phyplan_envs.catalog import TOOL_CATALOG, ToolKind

if TYPE_CHECKING:
    from phyplan_envs.task import Task

TOOL_MARKER = "{tool_table}"
SUCCESS_MARKER = "{success_rule}"
OBSERVATION_MARKER = "{observation_space_table}"
EPISODE_END_MARKER = "{episode_end}"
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
    Argument("render_mode", "str or None", "None", '``None``; ``"rgb_array"``: ``render()`` returns a (height, '
             'width, 3) uint8 image; ``"human"``: a MuJoCo viewer window shows the scene after ``reset`` and plays '
             'every trial in real time (needs a display: without one, ``ValueError``)'),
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
    InfoKey("invalid", "str", 'why the construction is impossible (a tool in two slots); ``""`` when it is valid'),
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
    InfoKey("first_success_trial", "int", "the first trial of the context that succeeded, from 1; 0 until "
            "one has"),
    InfoKey("material_params", "dict", "the chosen material choices' frictions (Slide: ``table_friction``)"),
    InfoKey("object_params", "dict", "the ball's or puck's true mass, friction and restitution"),
    InfoKey("trajectory", "Trajectory", "the object's centre every 10 ms of the trial: ``time`` (n,), "
            "``position`` (n, 3)"),
    InfoKey("sim_time", "float", "simulated seconds from release to the terminal event"),
    InfoKey("frames", "list[ndarray]", "the trial's rendered frames (only with ``record_trials=True``)"),
)

MAKE_AND_SEED = """\
``gym.make("phyplan_envs:phyplan/{name}-v{version}", **kwargs)`` needs no import: Gymnasium imports
``phyplan_envs``, which registers the ids, first. That form works wherever the id goes straight
to ``gym.make`` (``gym.make_vec`` too); RL Baselines3 Zoo refuses it: give the Zoo
``--gym-packages phyplan_envs`` and the id ``phyplan/{name}-v{version}``. ``env.spec.max_episode_steps``
is ``max_trials`` and no ``TimeLimit`` is added (see Truncation), so ``gym.make(id, max_trials=10)``
plays 10 trials and ``TimeAwareObservation`` reads the right episode length.
``reset(seed=s)`` seeds the goal sampler and, in the realistic setting, the context's noise and
physics draws; ``reset(options={{"goal": (x, y)}})`` sets the goal. The same seed and actions give
the same outcomes. Pixels:
``render_mode="rgb_array"`` renders the fixed camera as a (height, width, 3) uint8 image, and
``gymnasium.wrappers.AddRenderObservation`` makes it the observation (or, with
``render_only=False``, the ``"pixels"`` key of the ``Dict``)."""


ACTION_RULES = """\
Controls outside their bounds are clipped to them (the trial uses the clipped value) and reported
in ``info["clipped"]`` as control name -> (given, used). ``step`` raises ``ValueError`` naming the
offending entry, and plays no trial, for an action that is not a dict with exactly the keys
``"tools"`` and ``"controls"``; for ``tools`` of the wrong shape, with an entry that is not an
integer or is not an option of its position (the tool slots take 0 to 18); and for ``controls`` that
are not numeric, have the wrong shape or hold a NaN or inf. One tool option in two slots is no
error: that trial is invalid (not simulated, R = 0, ``info["event"] == "invalid"``, the reason in
``info["invalid"]``) and uses up a trial."""

EPISODE_END = """\
### Termination
``terminated`` is true after the first trial whose outcome lies in the goal square
(``info["success"]``), unless ``terminate_on_success=False``: then every trial is played and
``terminated`` stays false (``info["first_success_trial"]`` still records the first success).

### Truncation
``truncated`` is true after the ``max_trials``-th trial (default 5) when that trial did not
terminate the episode. The env counts the trials itself: ``gym.make`` adds no ``TimeLimit``, and
``env.spec.max_episode_steps`` is ``max_trials``. After either, ``step`` raises ``RuntimeError``
until ``reset``."""


def _table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> list[str]:
    """A Markdown table's lines; a "|" inside a cell would split its row, so it is refused."""
    for row in rows:
        if any("|" in cell for cell in row):
            raise ValueError(f"a table cell contains '|', which splits the row: {row!r}")
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:g}"


def tool_table() -> list[str]:
    """The Tools section's table: every catalog option with its kind and nominal parameters."""
    rows = []
    for variant in TOOL_CATALOG:
        empty = variant.kind is ToolKind.EMPTY
        rows.append((f"``{variant.option}``", variant.kind.value, variant.name,
                     _number(None if empty else variant.material.restitution), _number(variant.bob_mass),
                     _number(None if empty else variant.material.friction)))
    return ["The tool options, with their nominal parameters (``physics_variation`` draws the true ones",
            "around them; a contact pair takes the mean of its two materials):", ""] + _table(
        ("Option", "Kind", "Name", "Restitution", "Bob mass (kg)", "Friction"), rows)


def success_rule(task: "Task") -> list[str]:
    """The Goal section's success rule, from the task's goal square."""
    half = task.goal.half_size
    return ["Success (``info['success']``): the outcome p, the object's (x, y) when the trial ends (see",
            f"Episode End), lies in the {2 * half:g} m x {2 * half:g} m goal square around the goal g:",
            f"|p_x - g_x| <= {half:g} m and |p_y - g_y| <= {half:g} m."]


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
    return ["Every value has the type given here on every step, never ``None``, so that vector envs",
            "(``gym.make_vec``) can stack them.", ""] + _table(("Key", "Returned by", "Type", "Meaning"), rows)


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
    for marker, lines in ((TOOL_MARKER, tool_table()), (SUCCESS_MARKER, success_rule(task)),
                          (OBSERVATION_MARKER, observation_space_table()),
                          (EPISODE_END_MARKER, EPISODE_END.splitlines()), (INFO_MARKER, info_table()),
                          (ARGUMENTS_MARKER, arguments_table(task))):
        doc = _fill(doc, marker, lines)
    return doc
