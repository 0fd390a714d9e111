"""The agents the CLIs know: the ``phyplan.agents`` entry-point group, or a ``module:Class`` path.

A package makes its agents known by declaring entry points in that group (this project's own are
in ``setup.cfg``); see ``docs/leaderboard.md``. An entry point names either an :class:`AgentSpec`
(the agent's summary, paper row, fit budget and requirements, in a module light enough to import
without torch or an LLM client) or the agent class itself. This module names no agent.

Entry points are read from the installed package metadata. In a source checkout that metadata is
the ``phyplan.egg-info`` folder that ``pip install -e .`` writes (or, without installing,
``python -c "from setuptools import setup; setup()" egg_info``); it is read when the checkout is on
``sys.path``, and is stale until rewritten after ``setup.cfg`` changes.
"""
from __future__ import annotations

import dataclasses
import importlib.metadata
import re
from collections.abc import Callable
from typing import Any

from phyplan_agents.eval.agent_process import EntryPoint, load_entry_point
from phyplan_agents.eval.protocol import Agent
from phyplan_agents.eval.provenance import is_installed
from phyplan_envs.plugins import entry_points_by_name

#: The entry-point group agents register in.
ENTRY_POINT_GROUP = "phyplan.agents"
#: Real trials a training agent may spend in ``fit`` unless its spec or ``--fit-budget`` says otherwise:
#: what the quick leaderboard preset trains on (the paper's setting is 1000).
DEFAULT_FIT_BUDGET = 200
#: Says whether an agent can run on this machine: ``(True, "")`` or ``(False, reason)``.
AvailabilityCheck = Callable[[], tuple[bool, str]]
#: This project's packages of agents: the ``phyplan[agents]`` extra has what they import.
OWN_AGENT_PACKAGES = ("baselines", "phyplan_agents")
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


@dataclasses.dataclass(frozen=True)
class AgentSpec:
    """A registered agent.

    :param name: the CLI and results-folder name, e.g. ``"random"``.
    :param entry_point: ``"module:attribute"`` (or a callable) building the agent with no arguments.
    :param summary: one line for the leaderboard and ``--help``.
    :param paper_name: the agent's row in the paper's Table 1, if it has one.
    :param fit_budget: real trials ``fit`` may spend (agents that train).
    :param requires: Python packages the agent imports; missing ones make it unavailable.
    :param extra: the ``pip install phyplan[<extra>]`` extra that provides ``requires``.
    :param availability: an extra check, ``"module:function"`` or a callable returning
        ``(available, reason)`` (e.g. whether an LLM endpoint is configured).
    :param ablation: a row of a study of an agent's parts (one switched off, as the paper's ablations,
        or one added, as the robust variants): the paper preset runs it, the quick preset leaves it
        out unless it is named.
    """

    name: str
    entry_point: EntryPoint
    summary: str
    paper_name: str | None = None
    fit_budget: int = 0
    requires: tuple[str, ...] = ()
    extra: str | None = None
    availability: str | AvailabilityCheck | None = None
    ablation: bool = False

    def __post_init__(self):
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name):
            raise ValueError(f"agent name {self.name!r} must be letters, digits, '.', '_' or '-' (it names a "
                             "results folder)")

    def check_available(self) -> tuple[bool, str]:
        """``(True, "")`` if the agent can run here, else ``(False, why not)``."""
        missing = [package for package in self.requires if not is_installed(package)]
        if missing:
            hint = f"; install it with: pip install 'phyplan[{self.extra}]'" if self.extra else ""
            return False, f"needs the Python package(s) {', '.join(missing)}{hint}"
        if self.availability is None:
            return True, ""
        try:
            check = load_entry_point(self.availability)
        except ImportError as error:
            return False, f"cannot import {self.availability!r}: {error}"
        return check()


_REGISTERED: dict[str, AgentSpec] = {}  # register() calls of this process


def register(name: str, entry_point: EntryPoint, summary: str, **options) -> AgentSpec:
    """Make an agent known to this process under ``name`` (see :class:`AgentSpec` for the options).

    For a notebook or a test; a package registers its agents with ``phyplan.agents`` entry points,
    which every process (and the CLIs) see.
    """
    if name in agent_names():
        raise ValueError(f"an agent named {name!r} is already registered")
    _REGISTERED[name] = AgentSpec(name, entry_point, summary, **options)
    return _REGISTERED[name]


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    return entry_points_by_name(ENTRY_POINT_GROUP, "an agent")


def agent_names() -> list[str]:
    """The registered agents' names, sorted; no agent module is imported."""
    return sorted({*_entry_points(), *_REGISTERED})


def _spec_of(name: str, entry_point: str, target: Any) -> AgentSpec:
    """The :class:`AgentSpec` that ``entry_point`` (``module:attribute``, already loaded as ``target``) stands for."""
    if isinstance(target, AgentSpec):
        if target.name != name:
            raise ValueError(f"entry point {name!r} names the AgentSpec of {target.name!r} ({entry_point})")
        return target
    if not (isinstance(target, type) and issubclass(target, Agent)):
        raise ValueError(f"{entry_point} is neither an AgentSpec nor an Agent subclass: {target!r}")
    summary = (target.__doc__ or "").strip().split("\n")[0]
    trains = getattr(target, "capabilities", None) is not None and target.capabilities.trains
    return AgentSpec(name, entry_point, summary, fit_budget=DEFAULT_FIT_BUDGET if trains else 0)


def get_agent(name: str) -> AgentSpec:
    """The agent ``name``: a registered name, or ``module:Class`` / ``module:SPEC`` (imported here).

    An agent has one name, and so one results folder, however it is given: ``module:Class`` of a
    registered agent (its entry point names the class, or its spec's ``entry_point`` is that path) is
    that agent, and ``module:SPEC`` is the spec's name. Raises ``ValueError`` naming the known agents
    for an unknown name, and one line (not a traceback) when the agent's module cannot be imported.
    """
    if name in _REGISTERED:
        return _REGISTERED[name]
    registered = _entry_points()
    if name in registered:
        entry_point, value = registered[name], registered[name].value
    elif ":" in name:
        registered_spec = _registered_spec_with_entry_point(name)
        if registered_spec is not None:
            return registered_spec
        entry_point, value = None, name
    else:
        known = agent_names()
        hint = "" if known else (f" (no '{ENTRY_POINT_GROUP}' entry points were found: install the package with "
                                 "`pip install -e .`; see phyplan_agents.eval.registry)")
        raise ValueError(f"unknown agent {name!r}; registered agents are {known}, or give module:Class{hint}")
    try:
        target = entry_point.load() if entry_point is not None else load_entry_point(value)
    except ModuleNotFoundError as error:
        raise ValueError(_missing_module_message(name, value, error.name)) from None
    except (ImportError, AttributeError) as error:
        raise ValueError(f"agent {name!r} ({value}) cannot be loaded: {type(error).__name__}: {error}") from None
    if entry_point is not None:
        spec_name = name
    elif isinstance(target, AgentSpec):
        spec_name = target.name
    else:
        spec_name = value.replace(":", ".")  # a results-folder name for a module:Class path
    return _spec_of(spec_name, value, target)


def _registered_spec_with_entry_point(path: str) -> AgentSpec | None:
    """The registered agent that ``module:Class`` ``path`` builds, if any (so that it keeps its name)."""
    for name, entry_point in _entry_points().items():
        if entry_point.value == path:  # an entry point naming the class itself
            return get_agent(name)
    for spec in _REGISTERED.values():
        if spec.entry_point == path:
            return spec
    for name in _entry_points():
        try:
            spec = get_agent(name)
        except ValueError:  # an agent that cannot be loaded here is not the one asked for
            continue
        if spec.entry_point == path:
            return spec
    return None


def agent_package(entry_point: EntryPoint) -> str:
    """The top-level package of ``entry_point`` (``module:attribute``), e.g. ``"baselines"``."""
    return str(entry_point).partition(":")[0].split(".")[0]


def is_own_agent(entry_point: EntryPoint) -> bool:
    """Whether ``entry_point`` (``module:attribute``) is in one of this project's packages of agents."""
    return agent_package(entry_point) in OWN_AGENT_PACKAGES


def _missing_module_message(name: str, path: str, missing: str | None) -> str:
    """Why ``path`` (``module:attribute``) could not be imported: its own module is not there, or a
    package it imports is not installed (for this project's agents, the extra that has it)."""
    module = path.partition(":")[0]
    if missing is None or module == missing or module.startswith(f"{missing}."):
        return (f"agent {name!r}: cannot import module {module!r} (is its package installed, or its folder on "
                "PYTHONPATH?)")
    hint = " (this project's agents' packages: pip install 'phyplan[agents]')" if is_own_agent(path) else ""
    return f"agent {name!r} ({path}) needs the Python package {missing!r}, which is not installed{hint}"


def registered_agents() -> list[AgentSpec]:
    """Every registered agent's spec, in name order."""
    return [get_agent(name) for name in agent_names()]
