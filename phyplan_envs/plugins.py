"""Entry points of installed packages, read the same way by both plugin registries: tasks
(``phyplan.tasks``, :mod:`phyplan_envs.tasks`) and agents (``phyplan.agents``,
``phyplan_agents.eval.registry``).

Entry points are read from the installed packages' metadata (``importlib.metadata``). Both
registries name a plugin by its entry point's name; a name that two packages claim is an error that
names both, and an entry point that cannot be loaded is reported in one line naming it and its
package (:func:`describe_entry_point`).
"""
from __future__ import annotations

import importlib.metadata
from collections.abc import Callable


def describe_entry_point(entry_point: importlib.metadata.EntryPoint) -> str:
    """``'Name = module:attribute' of package dist-name 1.0``: which entry point, and whose."""
    distribution = getattr(entry_point, "dist", None)
    owner = "an unnamed package" if distribution is None else \
        f"package {distribution.metadata['Name']} {distribution.version}"
    return f"'{entry_point.name} = {entry_point.value}' of {owner}"


def entry_points_by_name(group: str, kind: str,
                         key: Callable[[str], str] = str) -> dict[str, importlib.metadata.EntryPoint]:
    """The entry points of ``group`` by name, in the order the installed packages list them.

    Two entry points whose names have one ``key`` (e.g. ``str.lower`` where names must differ in
    more than case) are a ``ValueError`` naming both, unless they name the same object (one
    package's metadata found twice on ``sys.path``). ``kind`` says what they register, with its
    article (``"an agent"``), for the error.
    """
    found: dict[str, importlib.metadata.EntryPoint] = {}
    for entry_point in importlib.metadata.entry_points(group=group):
        other = found.setdefault(key(entry_point.name), entry_point)
        if other.value != entry_point.value:
            names = repr(other.name) if other.name == entry_point.name else \
                f"{other.name!r} and {entry_point.name!r} (one name to the registry)"
            raise ValueError(f"two packages register {kind} named {names}: "
                             f"{describe_entry_point(other)} and {describe_entry_point(entry_point)}")
    return {entry_point.name: entry_point for entry_point in found.values()}
