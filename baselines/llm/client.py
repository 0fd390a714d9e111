"""Talking to the endpoint: one chat completion, with retries of transient HTTP failures.

The official ``openai`` client does the HTTP; its own retries are off, so that every failed attempt
is recorded (in the transcript, and in the agent's :meth:`~baselines.llm.agent.LLMAgent.diagnostics`)
and the backoff is configurable. Connection errors, timeouts, 408, 409, 429 and 5xx are retried with
exponential backoff; any other refusal, and an answer that is not JSON, cannot be fixed by retrying
and raise :class:`LLMEndpointError` at once.
"""
from __future__ import annotations

import json
import time
from typing import Any

import openai

from baselines.llm.config import LLMConfig

#: HTTP statuses worth retrying besides 5xx: timeout, conflict, rate limit (as the openai client does).
_TRANSIENT_STATUSES = (408, 409, 429)


class LLMEndpointError(RuntimeError):
    """The endpoint cannot serve the agent: it refused a request for a reason retrying cannot fix (bad key,
    unknown model, bad URL), or every request of a context failed. The harness fails the context with it."""


class NoUsableReply(Exception):
    """The endpoint kept failing or the trial's deadline passed: the agent plays its fallback."""


class ChatClient:
    """An OpenAI-compatible chat-completions endpoint, as :class:`LLMConfig` describes it."""

    def __init__(self, config: LLMConfig):
        self.config = config
        self._client = openai.OpenAI(base_url=config.endpoint, api_key=config.api_key or "no-key",
                                     timeout=config.timeout, max_retries=0)

    def complete(self, messages: list[dict[str, str]], requests: list[dict[str, Any]], deadline: float) -> str:
        """The reply to ``messages``, retrying transient failures with exponential backoff until ``deadline``
        (a ``time.monotonic()`` value). Every HTTP attempt is appended to ``requests``: its ``http_attempt``
        and ``wall_s``, and ``reply`` and ``usage``, or ``error``.

        :raises NoUsableReply: the retries or the deadline ran out.
        :raises LLMEndpointError: a refusal that retrying cannot fix.
        """
        config = self.config
        optional = {} if config.max_tokens is None else {"max_tokens": config.max_tokens}
        for attempt in range(1 + config.max_retries):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise NoUsableReply(f"no usable reply within act_deadline_s = {config.act_deadline_s:g} s")
            started = time.monotonic()
            request: dict[str, Any] = {"http_attempt": attempt + 1}
            requests.append(request)
            retry_after = 0.0
            try:
                response = self._client.chat.completions.create(
                    model=config.model, messages=messages, temperature=config.temperature,
                    timeout=min(config.timeout, remaining), **optional)
            except openai.APIStatusError as error:
                if error.status_code not in _TRANSIENT_STATUSES and error.status_code < 500:
                    request.update(wall_s=time.monotonic() - started, error=f"HTTP {error.status_code}")
                    raise LLMEndpointError(
                        f"the LLM endpoint {config.endpoint} refused the request with HTTP {error.status_code} "
                        f"({_server_message(error)}); check the model name {config.model!r}, the API key and that "
                        "the base URL ends in /v1") from None
                request["error"] = f"HTTP {error.status_code}: {_server_message(error)}"
                retry_after = _retry_after_s(error)
            except openai.APITimeoutError:
                request["error"] = f"timed out after {min(config.timeout, remaining):.3g} s"
            except openai.APIConnectionError as error:
                # The client's own message is only "Connection error."; its cause says what happened.
                request["error"] = f"connection failed: {error.__cause__ or error}"
            except json.JSONDecodeError:  # e.g. a web page: the base URL points at something else than the API
                request.update(wall_s=time.monotonic() - started, error="the answer is not JSON")
                raise LLMEndpointError(
                    f"the LLM endpoint {config.endpoint} answered with something that is not JSON; check that the "
                    "base URL is the OpenAI-compatible API root, ending in /v1") from None
            else:
                choice = response.choices[0] if response.choices else None
                reply = (choice.message.content if choice is not None and choice.message is not None else None) or ""
                usage = response.usage.model_dump() if response.usage is not None else None
                request.update(wall_s=time.monotonic() - started, reply=reply, usage=usage)
                return reply
            request["wall_s"] = time.monotonic() - started
            wait = max(config.retry_backoff_s * 2 ** attempt, retry_after)
            if attempt == config.max_retries or time.monotonic() + wait >= deadline:
                break
            time.sleep(wait)
        raise NoUsableReply(f"the endpoint failed {attempt + 1} time(s) in a row; last: {request['error']}")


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
