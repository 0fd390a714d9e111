"""The checks of config dataclass fields, by rule, that every agent's config runs in ``__post_init__``.

A field that breaks its rule is a :class:`ConfigValueError` naming the config, the field, the rule
and the value (``PPOConfig.epochs must be a positive integer, got -2``), so that a bad setting fails
where the config is built, not deep inside a fit.
"""
from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Collection, Mapping
from typing import Any


class ConfigValueError(ValueError):
    """A config field that breaks its rule; :attr:`field` names it (so a caller that read the value
    from somewhere, e.g. an environment variable, can say where)."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


def check_numbers(config: Any, *, positive: Collection[str] = (), non_negative: Collection[str] = (),
                  finite: Collection[str] = (), below: Mapping[str, float] | None = None,
                  within: Mapping[str, tuple[float, float]] | None = None) -> None:
    """Check the named number fields of the dataclass ``config`` by their rules: ``positive`` (> 0),
    ``non_negative`` (>= 0), ``finite`` (neither infinite nor NaN), ``below`` (< the bound) and
    ``within`` (in [low, high]); a field may have several rules, NaN breaks every one.

    Every named field must be a number (not a bool); one annotated ``int`` must be an int, and one
    annotated ``... | None`` may be None. Raises :class:`ConfigValueError` for the first field that
    breaks a rule, in the order ``positive``, ``non_negative``, ``finite``, ``below``, ``within``.
    """
    below, within = below or {}, within or {}
    types = {field.name: _annotation(field) for field in dataclasses.fields(config)}
    for name in dict.fromkeys([*positive, *non_negative, *finite, *below, *within]):
        value = getattr(config, name)
        integer = bool(re.search(r"\bint\b", types[name])) and not re.search(r"\bfloat\b", types[name])
        optional = bool(re.search(r"\bNone\b", types[name]))
        if optional and value is None:
            continue
        wrong_type = isinstance(value, bool) or not isinstance(value, int if integer else (int, float))
        in_range = not wrong_type and all((
            value > 0 if name in positive else True,
            value >= 0 if name in non_negative else True,
            math.isfinite(value) if name in finite else True,
            value < below[name] if name in below else True,
            within[name][0] <= value <= within[name][1] if name in within else True))
        if not in_range:  # NaN fails every comparison, so it is out of range too
            sign = "positive " if name in positive else "non-negative " if name in non_negative else ""
            rule = "a " + ("finite " if name in finite else "") + sign + ("integer" if integer else "number")
            rule += f" below {below[name]:g}" if name in below else ""
            rule += f" in [{within[name][0]:g}, {within[name][1]:g}]" if name in within else ""
            rule += " or None" if optional else ""
            raise ConfigValueError(name, f"{type(config).__name__}.{name} must be {rule}, got {value!r}")


def check_choices(config: Any, choices: Mapping[str, tuple[Any, ...]]) -> None:
    """Check that each field named in ``choices`` holds one of its options; raises :class:`ConfigValueError`."""
    for name, options in choices.items():
        value = getattr(config, name)
        if value not in options:
            raise ConfigValueError(name, f"{type(config).__name__}.{name} must be one of {options}, got {value!r}")


def _annotation(field: dataclasses.Field) -> str:
    """A field's annotation as written (a string under ``from __future__ import annotations``)."""
    return field.type if isinstance(field.type, str) else getattr(field.type, "__name__", repr(field.type))
