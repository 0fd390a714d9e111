"""The LLM agents: one conversation with a chat model per context, one reply per real trial.

1. :meth:`LLMAgent.reset` sends the task in words (:func:`~baselines.llm.prompt.task_prompt`);
2. :meth:`LLMAgent.act` asks for the trial's choice; a reply that cannot be used is re-asked with its
   error up to ``max_reply_retries`` times, then a uniformly random action is played (the *fallback*,
   what the Random baseline of the same kind would play);
3. :meth:`LLMAgent.observe` tells the model how the trial missed and its reward.

Failures are loud: a refusal that retrying cannot fix, or a context whose first fallback comes before
any request of the context succeeded (the endpoint is down or unreachable), raises
:class:`~baselines.llm.client.LLMEndpointError` and the harness fails the context with its message. Later
fallbacks are played and counted in :meth:`LLMAgent.diagnostics`. With ``transcript_dir`` set, every
context's conversation is saved to ``<transcript_dir>/<llm|llm-tools>/<task>/<context seed>.json``.

Run it like any agent::

    export OPENAI_BASE_URL=http://localhost:8000/v1 PHYPLAN_LLM_MODEL=Qwen/Qwen2.5-7B-Instruct
    phyplan-eval --agent llm --task Launch --contexts 20
"""
from __future__ import annotations

import dataclasses
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from baselines.llm.client import ChatClient, LLMEndpointError, NoUsableReply
from baselines.llm.config import NO_ENDPOINT_REASON, LLMConfig
from baselines.llm.prompt import describe_action, miss_report, reply_format, task_prompt, trial_feedback
from baselines.llm.replies import ReplyError, action_from_reply
from phyplan_agents import Action, Agent, AgentCapabilities, ConstructionControls, Observation, TaskDescription
from phyplan_agents.eval.results import write_json_atomic


class LLMAgent(Agent):
    """A chat model proposes the controls of the task's reference construction (the paper's LLM baseline).

    :param config: the endpoint and its settings; ``None`` reads them from the environment
        (:meth:`LLMConfig.from_env`), which is how the harness builds the agent.
    :param transcript_dir: where the transcripts go; overrides ``config.transcript_dir``.
    """

    capabilities = AgentCapabilities(chooses_tools=False)
    #: The registry name, also the transcripts' folder.
    variant = "llm"

    def __init__(self, config: LLMConfig | None = None, transcript_dir: str | os.PathLike | None = None):
        chooses_tools = type(self).capabilities.chooses_tools
        config = LLMConfig.from_env(choose_tools=chooses_tools) if config is None else config
        if config.choose_tools != chooses_tools:
            raise ValueError(f"LLMConfig.choose_tools={config.choose_tools} does not match {type(self).__name__}; "
                             f"use {'LLMToolsAgent' if config.choose_tools else 'LLMAgent'} (or make_llm_agent)")
        if not config.is_configured:
            raise ValueError(f"{NO_ENDPOINT_REASON}: set PHYPLAN_LLM_MODEL (or OPENAI_MODEL) and OPENAI_BASE_URL "
                             "(or OPENAI_API_KEY for api.openai.com)")
        if transcript_dir is not None:
            config = dataclasses.replace(config, transcript_dir=os.fspath(transcript_dir))
        self.config = config
        self.client = ChatClient(config)
        self.transcript_path: Path | None = None

    # -- the protocol --
    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        self.task = task
        self.rng = np.random.default_rng(seed)
        self.start_xy = np.asarray(obs["object_start"], dtype=float)[:2]
        self.goal_xy = np.asarray(obs["goal"], dtype=float)
        self.trials_played = 0
        self.best_reward = -math.inf
        prompt = task_prompt(task, obs, int(obs["trials_left"][0]), self.config.choose_tools)
        self.messages: list[dict[str, str]] = []
        # Everything goes in user messages: some chat templates (e.g. Gemma's) reject a system role.
        self._say(f"{prompt}\n\nTrial 1: reply with your choice.")
        if self.config.transcript_dir:
            self.transcript_path = Path(self.config.transcript_dir) / self.variant / task.name / f"{seed}.json"
        self.transcript: dict[str, Any] = {
            "agent": self.variant, "task": task.name, "env_id": task.env_id, "context_seed": seed,
            "goal": self.goal_xy.tolist(), "object_start": self.start_xy.tolist(),
            "config": self.config.public_dict(), "messages": self.messages, "trials": []}
        self._save_transcript()

    def act(self, obs: Observation) -> Action:
        record: dict[str, Any] = {"trial": self.trials_played + 1, "requests": [], "parse_errors": [],
                                  "fallback": None, "action": None}
        self.transcript["trials"].append(record)
        try:
            try:
                action = self._ask_for_action(record, deadline=time.monotonic() + self.config.act_deadline_s)
            except NoUsableReply as why:
                self._fail_if_the_endpoint_never_answered(str(why))
                action = self._fallback(record, str(why))
        except LLMEndpointError as error:
            record["error"] = str(error)
            raise
        finally:
            self._save_transcript()
        record["action"] = _jsonable(action)
        return action

    def observe(self, action: Action, reward: float, outcome_xy: np.ndarray, obs: Observation) -> None:
        self.trials_played += 1
        self.best_reward = max(self.best_reward, reward)
        report = miss_report(self.start_xy, self.goal_xy, outcome_xy, self.task.goal.half_size)
        record = self.transcript["trials"][-1]
        played = describe_action(self.task, action, self.config.choose_tools)
        if record["fallback"] is not None:
            played = f"no usable reply ({record['fallback']}), so a random choice was played: {played}"
        feedback = trial_feedback(self.task, self.trials_played, played, outcome_xy, report, reward,
                                  self.best_reward, trials_left=int(obs["trials_left"][0]))
        record.update(executed=_jsonable(action), reward=float(reward), outcome=np.asarray(outcome_xy).tolist(),
                      feedback=feedback)
        self._say(feedback)
        self._save_transcript()

    def diagnostics(self) -> dict[str, Any]:
        """How the current context went with the endpoint: trials ``fallbacks`` played at random, HTTP
        ``requests`` sent and ``failed_requests`` among them, and unusable replies (``reply_errors``)."""
        trials = self.transcript["trials"] if hasattr(self, "transcript") else []
        requests = [request for record in trials for request in record["requests"]]
        return {"fallbacks": sum(record["fallback"] is not None for record in trials),
                "requests": len(requests),
                "failed_requests": sum("error" in request for request in requests),
                "reply_errors": sum(len(record["parse_errors"]) for record in trials),
                "transcript": None if self.transcript_path is None else str(self.transcript_path)}

    # -- replies and actions --
    def _ask_for_action(self, record: dict[str, Any], deadline: float) -> Action:
        """The action of the model's next usable reply; unusable ones are re-asked with their error."""
        for attempt in range(1 + self.config.max_reply_retries):
            reply = self.client.complete(self.messages, record["requests"], deadline)
            self.messages.append({"role": "assistant", "content": reply})
            try:
                return action_from_reply(reply, self.task, self.config.choose_tools)
            except ReplyError as error:
                record["parse_errors"].append(str(error))
                if attempt < self.config.max_reply_retries:
                    self._say(f"Your reply could not be used: {error}. "
                              f"{reply_format(self.task, self.config.choose_tools)}")
        replies = 1 + self.config.max_reply_retries
        raise NoUsableReply(f"{replies} {'reply' if replies == 1 else 'replies'} could not be used")

    def _fail_if_the_endpoint_never_answered(self, why: str) -> None:
        """Raise rather than play a fallback when no request of this context has succeeded: the endpoint
        is down or unreachable (each trial already retried), and random actions would pass for the LLM's."""
        counts = self.diagnostics()
        if counts["requests"] == counts["failed_requests"]:
            raise LLMEndpointError(
                f"every request to the LLM endpoint {self.config.endpoint} failed in this context "
                f"({counts['requests']} of {counts['requests']}; {why}); check that the server is running and "
                "that the base URL (OPENAI_BASE_URL) points at it")

    def _fallback(self, record: dict[str, Any], reason: str) -> Action:
        """A uniform random action, as the Random baseline of the same kind would play, recorded with ``reason``."""
        construction = tuple(self.task.constructions.sample(self.rng).tolist()) if self.config.choose_tools else None
        record["fallback"] = reason
        return ConstructionControls(self.task, construction).sample(self.rng)

    # -- the transcript --
    def _say(self, content: str) -> None:
        """Add a user message, merged into the previous one if that is also the user's: some chat templates
        require user and assistant turns to alternate."""
        if self.messages and self.messages[-1]["role"] == "user":
            self.messages[-1]["content"] += "\n\n" + content
        else:
            self.messages.append({"role": "user", "content": content})

    def _save_transcript(self) -> None:
        # After every step, so that a context the harness kills at its deadline still leaves its conversation.
        if self.transcript_path is not None:
            write_json_atomic(self.transcript_path, self.transcript)


class LLMToolsAgent(LLMAgent):
    """The ``llm-tools`` variant: the model also chooses the construction (tools per slot, material choices)."""

    capabilities = AgentCapabilities(chooses_tools=True)
    variant = "llm-tools"


def make_llm_agent(config: LLMConfig, transcript_dir: str | os.PathLike | None = None) -> LLMAgent:
    """The agent of ``config``'s variant (``choose_tools`` picks :class:`LLMToolsAgent`)."""
    return (LLMToolsAgent if config.choose_tools else LLMAgent)(config, transcript_dir)


def _jsonable(action: Action) -> dict[str, list]:
    return {"tools": np.asarray(action["tools"]).tolist(), "controls": np.asarray(action["controls"]).tolist()}
