"""Where the LLM is and how to talk to it: :class:`LLMConfig`, read from the environment.

The harness builds the agent with no arguments in its own process, so every field can be set by a
variable, ``PHYPLAN_LLM_<FIELD>`` (``model``, ``base_url`` and ``api_key`` also ``OPENAI_MODEL``,
``OPENAI_BASE_URL`` and ``OPENAI_API_KEY``)::

    export OPENAI_BASE_URL=http://localhost:8000/v1 PHYPLAN_LLM_MODEL=Qwen/Qwen2.5-7B-Instruct
"""
from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from typing import Any

from phyplan_agents.common.checks import ConfigValueError, check_numbers
from phyplan_agents.eval.agent_process import OUTPUT_DIR_VARIABLE as AGENT_OUTPUT_DIR_VARIABLE

#: Why the agent cannot run (the leaderboard prints it after "not run: ").
NO_ENDPOINT_REASON = "no LLM endpoint configured"
#: Where requests go when no base URL is set.
DEFAULT_OPENAI_URL = "https://api.openai.com/v1"


@dataclasses.dataclass(frozen=True)
class LLMConfig:
    """Where the model is and how to talk to it; :meth:`from_env` reads every field from the environment."""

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
    transcript_dir: str = ""
    """folder the conversations are saved to, as <dir>/<llm|llm-tools>/<task>/<context seed>.json (empty: none;
    under the harness it defaults to the unit's folder beside its results, ``$PHYPLAN_AGENT_OUTPUT_DIR``)"""
    choose_tools: bool = False
    """the model also chooses the construction (llm-tools); otherwise it plays the reference construction"""

    def __post_init__(self):
        if self.base_url and not self.base_url.startswith(("http://", "https://")):
            raise ConfigValueError("base_url", f"LLMConfig.base_url must start with http:// or https:// (e.g. "
                                               f"http://localhost:8000/v1), got {self.base_url!r}")
        check_numbers(self, positive=("timeout", "act_deadline_s", "max_tokens"),
                      non_negative=("retry_backoff_s", "max_retries", "max_reply_retries"),
                      within={"temperature": (0.0, 2.0)})

    @property
    def is_configured(self) -> bool:
        """A model and somewhere to send it: a base URL (local servers) or an API key (api.openai.com)."""
        return bool(self.model) and bool(self.base_url or self.api_key)

    @property
    def endpoint(self) -> str:
        """The API root requests go to (for messages)."""
        return self.base_url or DEFAULT_OPENAI_URL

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
            if field.name == "transcript_dir":  # under the harness, the unit's own folder beside its results
                names.append(AGENT_OUTPUT_DIR_VARIABLE)
            name = next((n for n in names if environ.get(n, "").strip()), None)
            if name is not None:
                values[field.name] = _parse_env_value(name, environ[name].strip(), field.type)
                variables[field.name] = name
        try:
            return cls(**values)
        except ConfigValueError as error:
            name = variables[error.field]  # only values read here reach the checks
            raise ConfigValueError(error.field, f"{name}={environ[name].strip()!r}: {error}") from None

    def public_dict(self) -> dict[str, Any]:
        """The configuration without the API key (for transcripts)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if k != "api_key"}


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
