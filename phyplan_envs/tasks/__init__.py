"""The registry of tasks: every ``phyplan.tasks`` entry point of the installed packages.

This package's five tasks are entry points like any other's (``setup.cfg``: ``Launch =
phyplan_envs.tasks.launch:Launch``); a task of another package is one entry point in the same
group (``docs/tasks.md``, "Adding a task from another package"). Each becomes a Gymnasium id
(``phyplan_envs`` registers ``phyplan/<name>-v<version>``), a ``--task`` of the CLIs and a
leaderboard column.

The registry is read once, at import, so that the env ids exist after ``import phyplan_envs``:

* an entry point that cannot be loaded (its module does not import, it is not a :class:`Task`
  subclass, its name is not the class's) is left out with a one-line warning naming it and its
  package, and asking for that task by name raises the same line (:func:`get_task`), so one broken
  plugin does not take the benchmark down (one of ours raises: it is a bug of this package);
* two packages registering one name (in any case: names are also folders and CLI words), or two
  tasks whose realistic-setting streams would coincide (:func:`phyplan_envs.seeding.env_stream_key`),
  is a ``ValueError`` naming both.

Every registered class gets its documentation page rendered here, once, after the classes exist
(``docs_tables.render_pages``): rendering needs each task's description, which is built from the
task, so ``phyplan_envs.task`` cannot do it while a class is being created.
"""
from __future__ import annotations

import importlib.metadata
import re
import warnings

from phyplan_envs import docs_tables
from phyplan_envs.plugins import describe_entry_point, entry_points_by_name
from phyplan_envs.seeding import env_stream_key
from phyplan_envs.task import Task

#: The entry-point group tasks register in.
ENTRY_POINT_GROUP = "phyplan.tasks"
#: The distribution whose tasks (the paper's) are listed first.
OWN_DISTRIBUTION = "phyplan"
#: A task name: it is part of an env id, a results folder and a CLI word.
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def _load(entry_point: importlib.metadata.EntryPoint) -> type[Task]:
    """The task class ``entry_point`` names, checked and its page rendered; ``ValueError`` (one line) if it is not one."""
    where = f"task entry point {describe_entry_point(entry_point)}"
    try:
        task_class = entry_point.load()
    except Exception as error:  # a plugin's import may fail in any way; it is reported, not raised
        raise ValueError(f"{where} cannot be loaded: {_one_line(error)}") from error
    if not (isinstance(task_class, type) and issubclass(task_class, Task)):
        raise ValueError(f"{where} is not a phyplan_envs.task.Task subclass: {task_class!r}")
    name = getattr(task_class, "name", None)
    if name != entry_point.name:
        raise ValueError(f"{where} names a task whose name is {name!r}: the entry point's name must be the task's")
    if not _NAME.fullmatch(name):
        raise ValueError(f"{where}: a task name is a letter then letters, digits or '_', got {name!r}")
    version = getattr(task_class, "version", None)
    if not isinstance(version, int) or isinstance(version, bool) or version < 0:
        raise ValueError(f"{where}: version must be a non-negative integer, got {version!r}")
    try:
        docs_tables.render_pages([task_class])  # builds its description: a task that cannot be described fails here
    except Exception as error:
        raise ValueError(f"{where} cannot be described: {_one_line(error)}") from error
    return task_class


def _one_line(error: Exception) -> str:
    return " ".join(f"{type(error).__name__}: {error}".split())


def _is_foreign(entry_point: importlib.metadata.EntryPoint) -> bool:
    distribution = getattr(entry_point, "dist", None)
    return distribution is None or distribution.metadata["Name"] != OWN_DISTRIBUTION


def read_registry() -> tuple[dict[str, type[Task]], dict[str, str]]:
    """Read the ``phyplan.tasks`` entry points of the installed packages now: (the task classes by name,
    the one-line reason by name of each that failed to load). :data:`TASKS` and :data:`BROKEN_TASKS` are
    what it returned at import."""
    found = entry_points_by_name(ENTRY_POINT_GROUP, "a task", key=str.lower)
    ordered = sorted(found.values(), key=lambda entry_point: (_is_foreign(entry_point), entry_point.name))
    tasks: dict[str, type[Task]] = {}
    broken: dict[str, str] = {}
    streams: dict[int, importlib.metadata.EntryPoint] = {}
    for entry_point in ordered:
        other = streams.setdefault(env_stream_key(entry_point.name), entry_point)
        if other is not entry_point:
            raise ValueError(f"tasks {other.name!r} and {entry_point.name!r} would draw the same realistic-setting "
                             f"streams (their names share the CRC-32 that keys them): rename one of "
                             f"{describe_entry_point(other)} and {describe_entry_point(entry_point)}")
    for entry_point in ordered:
        try:
            tasks[entry_point.name] = _load(entry_point)
        except ValueError as error:
            if not _is_foreign(entry_point):
                raise  # a bug of this package, with its traceback, rather than a plugin's misfortune
            broken[entry_point.name] = str(error)
            warnings.warn(str(error), stacklevel=2)
    return tasks, broken


#: Every task that loaded, by name: this package's first, then the others; each group in name order.
TASKS: dict[str, type[Task]]
#: Why each task whose entry point is broken was left out, by name (one line each).
BROKEN_TASKS: dict[str, str]
TASKS, BROKEN_TASKS = read_registry()
#: The held-out tasks' names (``Task.held_out``), in registry order: registered and simulated like the
#: others, but left out of "all tasks" (:data:`OPEN_TASKS`), so that no agent is tuned on them before
#: the frozen rerun (docs/tasks.md section 11).
HELD_OUT_TASKS: tuple[str, ...] = tuple(name for name, task_class in TASKS.items() if task_class.held_out)
#: The tasks "all tasks" means wherever agents run (``--task all``, the quick preset, the agents'
#: tests, the examples): every registered task but the held-out ones.
OPEN_TASKS: tuple[str, ...] = tuple(name for name in TASKS if name not in HELD_OUT_TASKS)


def get_task(name: str) -> type[Task]:
    """The registered task class ``name``; ``ValueError`` naming the tasks (or why ``name`` is broken)."""
    if name in TASKS:
        return TASKS[name]
    if name in BROKEN_TASKS:
        raise ValueError(BROKEN_TASKS[name])
    hint = "" if TASKS else (f" (no '{ENTRY_POINT_GROUP}' entry points were found: install the package with "
                             "`pip install -e .`; see phyplan_envs.tasks)")
    raise ValueError(f"unknown task {name!r}; tasks are {list(TASKS)}{hint}")


def __getattr__(name: str) -> type[Task]:
    """``phyplan_envs.tasks.<Name>`` is the registered class, whose docstring is the task's page
    (``help(phyplan_envs.tasks.Bridge)``)."""
    if name in TASKS:
        return TASKS[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["BROKEN_TASKS", "ENTRY_POINT_GROUP", "HELD_OUT_TASKS", "OPEN_TASKS", "TASKS",
           "get_task", "read_registry", *TASKS]
