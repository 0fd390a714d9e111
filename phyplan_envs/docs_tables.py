"""The task documentation pages: their tables (tools, actions, observation, arguments, info) and
the rules every task shares (actions, success, episode end).

A task docstring places ``{tool_table}``, ``{action_space_table}``, ``{success_rule}``,
``{observation_space_table}``, ``{episode_end}``, ``{info_table}`` and ``{arguments_table}`` where
they belong; :func:`render_page` fills them in from the task's :class:`TaskDescription`, and
``phyplan_envs.tasks`` calls :func:`render_pages` once, after its task classes exist. The rows are
data here rather than prose in five docstrings, and ``tests/envs/test_docs.py`` checks them against
the catalog, the env's spaces, its constructor and the info it returns, so a page cannot drift from
the code.

A page is rendered from the description (plain data), so neither the ``Task`` class nor the env is
imported here (the env imports the tasks, whose pages are rendered while they load): the tests are
what tie these rows to the env.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable

from phyplan_envs.catalog import TOOL_CATALOG, ToolKind
from phyplan_envs.description import TaskDescription, describe

ACTION_MARKER = "{action_space_table}"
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
``gym.make("phyplan_envs:{env_id}", **kwargs)`` needs no import: Gymnasium imports
``phyplan_envs``, which registers the ids, first. That form works wherever the id goes straight
to ``gym.make`` (``gym.make_vec`` too); RL Baselines3 Zoo refuses it: give the Zoo
``--gym-packages phyplan_envs`` and the id ``{env_id}``. ``env.spec.max_episode_steps``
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


def _format_bound(value: float) -> str:
    """A bound as a multiple of pi where it is one (pi/12, 3pi/2), else as a number."""
    for numerator, denominator in ((0, 1), (1, 12), (1, 2), (1, 1), (3, 2)):
        for sign in (1, -1):
            if math.isclose(value, sign * numerator * math.pi / denominator, abs_tol=1e-12):
                if numerator == 0:
                    return "0"
                text = ("" if numerator == 1 else str(numerator)) + "pi" + ("" if denominator == 1 else f"/{denominator}")
                return ("-" if sign < 0 else "") + text
    return f"{value:g}"


def action_space_table(description: TaskDescription) -> list[str]:
    """The Action Space section's lines: the spaces, a row per control, then the rules."""
    layout, constructions = description.layout, description.constructions
    rows = [f"``Dict(tools=MultiDiscrete({list(constructions.option_counts)}), "
            f"controls=Box({len(layout.controls)}))``, physical units:", "",
            "| Num | Control | Unit | Min | Max | Used by |", "|---|---|---|---|---|---|"]
    for index, control in enumerate(layout.controls):
        reader = layout.reader(index)
        used_by = "every construction" if reader is None else f"{reader[1].value} in {description.slots[reader[0]].name}"
        rows.append(f"| {index} | {control.name} | {control.unit} | {_format_bound(control.low)} | "
                    f"{_format_bound(control.high)} | {used_by} |")
    return rows + [""] + ACTION_RULES.splitlines()


def success_rule(description: TaskDescription) -> list[str]:
    """The Goal section's success rule, from the task's goal square."""
    half = description.goal.half_size
    return ["Success (``info['success']``): the outcome p, the object's (x, y) when the trial ends (see",
            f"Episode End), lies in the {2 * half:g} m x {2 * half:g} m goal square around the goal g:",
            f"|p_x - g_x| <= {half:g} m and |p_y - g_y| <= {half:g} m."]


def observation_space_table() -> list[str]:
    """The Observation Space section's lines."""
    rows = [(f"``{k.key}``", str(k.shape), k.unit, k.low, k.high, k.description) for k in OBSERVATION_KEYS]
    return ["``Dict`` of float32 ``Box`` spaces:", ""] + _table(
        ("Key", "Shape", "Unit", "Min", "Max", "Description"), rows)


def arguments_table(description: TaskDescription) -> list[str]:
    """The Arguments section's lines for a task: the table, then making, seeding and pixels."""
    rows = [(f"``{a.name}``", a.type, a.default or f'"{description.name}"', a.description) for a in ARGUMENTS]
    return (_table(("Parameter", "Type", "Default", "Description"), rows) + [""]
            + MAKE_AND_SEED.format(env_id=description.env_id).splitlines())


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


def render_page(doc: str | None, description: TaskDescription) -> str | None:
    """``doc`` with its table markers filled in from the task's ``description``."""
    if doc is None:
        return None
    for marker, lines in ((ACTION_MARKER, action_space_table(description)), (TOOL_MARKER, tool_table()),
                          (SUCCESS_MARKER, success_rule(description)),
                          (OBSERVATION_MARKER, observation_space_table()),
                          (EPISODE_END_MARKER, EPISODE_END.splitlines()), (INFO_MARKER, info_table()),
                          (ARGUMENTS_MARKER, arguments_table(description))):
        doc = _fill(doc, marker, lines)
    return doc


def render_pages(task_classes: Iterable[type]) -> None:
    """Fill in the markers of each task class's docstring, its documentation page (``help(cls)``).

    Called once by ``phyplan_envs.tasks`` after the classes exist; a page without markers is left
    as it is, so a second call changes nothing.
    """
    for task_class in task_classes:
        task_class.__doc__ = render_page(task_class.__doc__, describe(task_class(), fixtures=()))
