"""What an agent was configured as when it produced a result, and the hash that freezes it.

Every result file records the agent's configuration: its registry entry (the
:class:`~phyplan_agents.eval.registry.AgentSpec` fields) and, when the agent exposes its
hyperparameters as a dataclass in ``agent.config`` (as every agent of this project does), that
dataclass as a dict. The configuration hash is a stable digest of what changes the agent's
behaviour: its entry point, its config dataclass, the fit budget it ran with and, for an agent that
loads trained parameters it ships (PhyPlan's PINN skills), a digest of those files
(:func:`weights_record`), so that retrained weights are a new configuration. A spec's
``summary``, ``requires`` and the like are recorded but not hashed (rewording a summary does not
change a result), and neither are config fields that only say where files go (names ending in
``_dir`` or ``_path``, e.g. a model cache). Secrets (field names containing ``key``, ``token``,
``secret`` or ``password``) are never written: they are recorded as ``"<set>"`` or ``""``.

The leaderboard refuses to put results of one agent with different hashes in one table, and a
resumed unit refuses to continue with an agent whose hash changed (``docs/leaderboard.md``,
"Dev and test").
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

#: Config fields that say where files go, not how the agent behaves: recorded, not hashed.
_LOCATION_FIELD = re.compile(r".*_(dir|path)$")
_SECRET_FIELD = re.compile(r".*(key|token|secret|password).*", re.IGNORECASE)
#: The hash's length in hex digits: short enough to read in a table, long enough not to collide.
HASH_LENGTH = 12


def _json_ready(value: Any) -> Any:
    """``value`` with tuples as lists, paths as text, numpy scalars as numbers, callables as
    ``module:name`` and anything else exotic as its repr."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _json_ready(dataclasses.asdict(value))
    if isinstance(value, Mapping):
        return {str(key): _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if hasattr(value, "item"):  # a numpy scalar
        return value.item()
    if callable(value):
        return f"{getattr(value, '__module__', '?')}:{getattr(value, '__qualname__', repr(value))}"
    return repr(value)


def _redacted(config: dict[str, Any]) -> dict[str, Any]:
    redacted = {}
    for key, value in config.items():
        if isinstance(value, dict):
            value = _redacted(value)
        elif _SECRET_FIELD.fullmatch(key) and isinstance(value, str):
            value = "<set>" if value else ""
        redacted[key] = value
    return redacted


def agent_config(agent: Any) -> dict[str, Any] | None:
    """``agent.config`` as a JSON-ready dict with secrets redacted, or None if it is not a dataclass."""
    config = getattr(agent, "config", None)
    if not (dataclasses.is_dataclass(config) and not isinstance(config, type)):
        return None
    return _redacted(_json_ready(config))


def spec_record(spec: Any) -> dict[str, Any]:
    """An :class:`~phyplan_agents.eval.registry.AgentSpec` (any dataclass) as a JSON-ready dict."""
    return _json_ready(spec)


def _behaviour(config: dict[str, Any] | None) -> dict[str, Any] | None:
    if config is None:
        return None
    return {key: _behaviour(value) if isinstance(value, dict) else value
            for key, value in config.items() if not _LOCATION_FIELD.fullmatch(key)}


def weights_record(files: Iterable[str | os.PathLike]) -> dict[str, Any] | None:
    """The digest of the trained-parameter files an agent loads (its ``weights()``), or None if it loads none.

    ``{"files": {name: sha256 of its bytes}, "digest": sha256 over the names and their digests}``; the
    names are the files' base names, so the digest does not depend on where the package is installed.
    """
    paths = [Path(file) for file in files]
    if not paths:
        return None
    names = [path.name for path in paths]
    if len(set(names)) != len(names):
        raise ValueError(f"the weight files an agent loads need distinct names, got {sorted(map(str, paths))}")
    missing = [str(path) for path in paths if not path.is_file()]
    if missing:
        raise FileNotFoundError(f"the agent declares weight files that do not exist: {missing}")
    digests = {path.name: hashlib.sha256(path.read_bytes()).hexdigest() for path in sorted(paths, key=lambda p: p.name)}
    return {"files": digests, "digest": hashlib.sha256(json.dumps(digests, sort_keys=True).encode()).hexdigest()}


def configuration_hash(entry_point: str, config: dict[str, Any] | None, fit_budget: int,
                       weights: dict[str, Any] | None = None) -> str:
    """The stable hash of an agent's configuration: entry point, config (locations left out), fit budget and
    the digest of the weights it loads (left out of the payload for an agent that loads none, so such an
    agent's hash is what it was before weights were hashed)."""
    payload = {"entry_point": entry_point, "config": _behaviour(config), "fit_budget": fit_budget}
    if weights is not None:
        payload["weights"] = weights["digest"]
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:HASH_LENGTH]


def configuration_record(spec: dict[str, Any], entry_point: str, config: dict[str, Any] | None,
                         fit_budget: int, weights: dict[str, Any] | None = None) -> dict[str, Any]:
    """What a result file records under ``configuration``: the spec, the config, the fit budget, the
    weights' digests (:func:`weights_record`; None for an agent that loads none) and the hash."""
    return {"spec": spec, "config": config, "fit_budget": fit_budget, "weights": weights,
            "hash": configuration_hash(entry_point, config, fit_budget, weights)}


class ConfigurationMismatch(ValueError):
    """Results of one agent come from different configurations (hashes) and must not be mixed."""
