"""The LLM agents end to end: the real ``openai`` client against a scripted chat server on 127.0.0.1.

Every test starts its own :class:`FakeChatServer` (real HTTP on an ephemeral loopback port); the agent
plays real Launch trials. Nothing leaves the machine.
"""
import json
import math
import socket
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from baselines.llm.agent import LLMAgent, LLMToolsAgent
from baselines.llm.client import LLMEndpointError
from baselines.llm.config import LLMConfig
from baselines.llm.prompt import miss_report
from tests.support.fake_chat_server import FakeChatServer, http_error, raw, reply, slow
from phyplan_agents import UnitSpec, run_unit
from phyplan_agents.eval.contexts import agent_seed

GOAL = np.array([-0.32, -0.21])
SEED = 7


def controls_reply(plane: float, release: float) -> str:
    return json.dumps({"slot1_pendulum_plane": plane, "slot1_pendulum_release": release})


GOOD = reply(f"Aim at the goal: {controls_reply(-0.99, 0.9)}")


@pytest.fixture(scope="module")
def launch_env():
    env = gym.make("phyplan/Launch-v0", max_trials=3)
    yield env
    env.close()


def test_config(server: FakeChatServer, tmp_path, **overrides) -> LLMConfig:
    settings = dict(model="test-model", base_url=server.url, api_key="sk-test", temperature=0.0, timeout=2.0,
                    max_retries=2, retry_backoff_s=0.01, max_reply_retries=2, act_deadline_s=10.0,
                    transcript_dir=str(tmp_path))
    return LLMConfig(**{**settings, **overrides})


test_config.__test__ = False  # a helper, not a test


def play(agent: LLMAgent, env: gym.Env, trials: int, seed: int = SEED) -> list[tuple[dict, float, dict]]:
    """``trials`` real trials of one context, as the harness plays them; returns (action, reward, info)."""
    obs, _ = env.reset(options={"goal": GOAL})
    agent.reset(env.unwrapped.description, obs, seed)
    played = []
    for _ in range(trials):
        action = agent.act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        agent.observe(action, reward, info["outcome"], obs)
        played.append((action, reward, info))
        if terminated or truncated:
            break
    return played


def transcript(agent: LLMAgent) -> dict:
    return json.loads(agent.transcript_path.read_text())


def roles_alternate(messages: list[dict]) -> bool:
    expected = ["user", "assistant"] * (len(messages) // 2) + ["user"] * (len(messages) % 2)
    return [m["role"] for m in messages] == expected


def test_plays_real_trials_with_feedback_and_transcript(launch_env, tmp_path):
    replies = [controls_reply(-0.99, 0.9), controls_reply(-1.1, 1.2), controls_reply(-0.9, 0.6)]
    with FakeChatServer([reply(text) for text in replies]) as server:
        agent = LLMAgent(test_config(server, tmp_path))
        played = play(agent, launch_env, trials=3)
    assert len(played) == 3 and len(server.requests) == 3
    for (action, _, _), text in zip(played, replies):
        assert action["tools"].tolist() == [12]  # the reference construction
        values = json.loads(text)
        np.testing.assert_allclose(action["controls"][[1, 2]], [values["slot1_pendulum_plane"],
                                                                values["slot1_pendulum_release"]])
    first = server.requests[0]
    assert (first["model"], first["temperature"]) == ("test-model", 0.0)
    assert len(first["messages"]) == 1 and "centred at (-0.320, -0.210)" in first["messages"][0]["content"]
    assert "slot1_pendulum_release (rad, from 0.2618 to 1.5708)" in first["messages"][0]["content"]
    for number, request in enumerate(server.requests[1:], start=1):
        assert roles_alternate(request["messages"]) and len(request["messages"]) == 2 * number + 1
        _, reward, info = played[number - 1]
        feedback = request["messages"][-1]["content"]
        expected = miss_report(np.zeros(2), GOAL, info["outcome"], 0.05).text()
        assert feedback.startswith(f"Trial {number} result: slot1_pendulum_plane = ")
        assert f": {expected}. Reward {reward:.3f}" in feedback
        assert f"Trial {number + 1}: reply with your choice." in feedback
    saved = transcript(agent)
    assert agent.transcript_path == tmp_path / "llm" / "Launch" / f"{SEED}.json"
    assert (saved["agent"], saved["task"], saved["context_seed"], saved["config"]["model"]) == \
        ("llm", "Launch", SEED, "test-model")
    assert "api_key" not in saved["config"] and "sk-test" not in agent.transcript_path.read_text()
    assert len(saved["messages"]) == 7  # prompt, then (reply, feedback) per trial
    assert "reply with your choice" not in saved["messages"][-1]["content"]  # no trial left
    for record, (_, reward, info), text in zip(saved["trials"], played, replies):
        assert record["fallback"] is None and record["parse_errors"] == []
        assert record["requests"][0]["reply"] == text and record["requests"][0]["usage"]["total_tokens"] > 0
        assert record["reward"] == pytest.approx(reward) and record["outcome"] == info["outcome"].tolist()


def test_malformed_reply_is_reasked_with_its_error(launch_env, tmp_path):
    with FakeChatServer([reply("I would swing it quite hard."), GOOD]) as server:
        agent = LLMAgent(test_config(server, tmp_path))
        (action, _, _), = play(agent, launch_env, trials=1)
    np.testing.assert_allclose(action["controls"][[1, 2]], [-0.99, 0.9])
    reask = server.requests[1]["messages"]
    assert roles_alternate(reask)
    assert reask[-1]["content"].startswith("Your reply could not be used: the reply has no JSON object. Reply format:")
    record = transcript(agent)["trials"][0]
    assert record["parse_errors"] == ["the reply has no JSON object"] and record["fallback"] is None


def test_out_of_range_replies_fall_back_to_random_and_say_so(launch_env, tmp_path):
    too_far = reply(controls_reply(-0.5, 2.5))
    with FakeChatServer([too_far, too_far, GOOD]) as server:
        agent = LLMAgent(test_config(server, tmp_path, max_reply_retries=1))
        played = play(agent, launch_env, trials=2)
    (fallback, _, _), (second, _, _) = played
    controls = launch_env.unwrapped.description.controls
    assert fallback["tools"].tolist() == [12]
    for index in (1, 2):
        assert controls[index].low <= fallback["controls"][index] <= controls[index].high
    np.testing.assert_allclose(second["controls"][[1, 2]], [-0.99, 0.9])
    record = transcript(agent)["trials"][0]
    assert record["fallback"] == "2 replies could not be used"
    assert record["parse_errors"] == ["slot1_pendulum_release = 2.5 is outside its bounds [0.2618, 1.5708]"] * 2
    assert record["action"]["controls"] == fallback["controls"].tolist()
    feedback = server.requests[2]["messages"][-1]["content"]
    assert roles_alternate(server.requests[2]["messages"])
    assert feedback.startswith("Trial 1 result: no usable reply (2 replies could not be used), so a random choice "
                               "was played: slot1_pendulum_plane = ")


@pytest.mark.parametrize("failure, error", [
    (http_error(500), "HTTP 500"),
    (http_error(429, retry_after_ms="50"), "HTTP 429"),
    (http_error(503, retry_after="0.05"), "HTTP 503"),
])
def test_transient_http_errors_are_retried(launch_env, tmp_path, failure, error):
    with FakeChatServer([failure, GOOD]) as server:
        agent = LLMAgent(test_config(server, tmp_path))
        started = time.monotonic()
        (action, _, _), = play(agent, launch_env, trials=1)
    assert len(server.requests) == 2
    np.testing.assert_allclose(action["controls"][[1, 2]], [-0.99, 0.9])
    if failure.headers:  # the server's Retry-After outlasts our 0.01 s backoff, and wins
        assert time.monotonic() - started >= 0.05
    requests = transcript(agent)["trials"][0]["requests"]
    assert requests[0]["error"].startswith(error) and "reply" in requests[1]


def test_slow_reply_times_out_and_is_retried(launch_env, tmp_path):
    with FakeChatServer([slow(1.5, GOOD.content), GOOD]) as server:
        agent = LLMAgent(test_config(server, tmp_path, timeout=0.3))
        (action, _, _), = play(agent, launch_env, trials=1)
    np.testing.assert_allclose(action["controls"][[1, 2]], [-0.99, 0.9])
    assert transcript(agent)["trials"][0]["requests"][0]["error"] == "timed out after 0.3 s"


def test_trial_deadline_bounds_a_hanging_endpoint(launch_env, tmp_path):
    with FakeChatServer([GOOD], default=lambda body: slow(3.0, GOOD.content)) as server:
        agent = LLMAgent(test_config(server, tmp_path, timeout=5.0, act_deadline_s=0.4))
        started = time.monotonic()
        play(agent, launch_env, trials=2)  # the first trial is answered, the second hangs
    assert time.monotonic() - started < 2.5  # without the deadline: 3 requests of 3 s
    assert "timed out after 0.4 s" in transcript(agent)["trials"][1]["fallback"]


def test_a_context_whose_every_request_fails_is_a_failed_context(launch_env, tmp_path):
    with FakeChatServer(default=lambda body: http_error(500)) as server:
        agent = LLMAgent(test_config(server, tmp_path, max_retries=1))
        with pytest.raises(LLMEndpointError, match=f"every request to the LLM endpoint {server.url} failed in this "
                                                   r"context \(2 of 2; .*last: HTTP 500: scripted HTTP 500\)"):
            play(agent, launch_env, trials=1)
    assert len(server.requests) == 2  # the first try and one retry, then no random action is played
    assert agent.diagnostics() == {"fallbacks": 0, "requests": 2, "failed_requests": 2, "reply_errors": 0,
                                   "transcript": str(agent.transcript_path)}
    record = transcript(agent)["trials"][0]
    assert record["fallback"] is None and "every request" in record["error"]


def test_fallbacks_after_the_endpoint_answered_are_counted(launch_env, tmp_path):
    with FakeChatServer([GOOD], default=lambda body: http_error(503)) as server:
        agent = LLMAgent(test_config(server, tmp_path, max_retries=1))
        (first, _, _), (second, reward, _) = play(agent, launch_env, trials=2)
    np.testing.assert_allclose(first["controls"][[1, 2]], [-0.99, 0.9])
    assert second["tools"].tolist() == [12] and math.isfinite(reward)  # the random fallback was played
    assert agent.diagnostics() == {"fallbacks": 1, "requests": 3, "failed_requests": 2, "reply_errors": 0,
                                   "transcript": str(agent.transcript_path)}
    assert transcript(agent)["trials"][1]["fallback"] == \
        "the endpoint failed 2 time(s) in a row; last: HTTP 503: scripted HTTP 503"


def test_diagnostics_are_per_context(launch_env, tmp_path):
    with FakeChatServer([reply("no JSON here"), GOOD, GOOD]) as server:
        agent = LLMAgent(test_config(server, tmp_path))
        play(agent, launch_env, trials=1)
        first = agent.diagnostics()
        play(agent, launch_env, trials=1, seed=SEED + 1)
    assert (first["reply_errors"], first["requests"]) == (1, 2)
    assert agent.diagnostics() == {"fallbacks": 0, "requests": 1, "failed_requests": 0, "reply_errors": 0,
                                   "transcript": str(tmp_path / "llm" / "Launch" / f"{SEED + 1}.json")}


def dead_port_url() -> str:
    """The base URL of a loopback port nothing listens on (bound, then released)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    return f"http://127.0.0.1:{port}/v1"


def test_a_dead_port_fails_the_context_naming_the_endpoint(launch_env, tmp_path):
    url = dead_port_url()
    agent = LLMAgent(LLMConfig(model="test-model", base_url=url, max_retries=1, retry_backoff_s=0.01))
    with pytest.raises(LLMEndpointError, match=f"every request to the LLM endpoint {url} failed.*connection "
                                               "failed: .*[Cc]onnection refused"):
        play(agent, launch_env, trials=1)
    assert agent.diagnostics()["failed_requests"] == agent.diagnostics()["requests"] == 2


def test_the_harness_records_a_dead_endpoint_as_failed_contexts(tmp_path, monkeypatch):
    """The reported bug: with OPENAI_BASE_URL at a dead port every trial fell back to random and the unit
    reported no failure, with random's regret."""
    url = dead_port_url()
    monkeypatch.setenv("OPENAI_BASE_URL", url)
    monkeypatch.setenv("PHYPLAN_LLM_MODEL", "test-model")
    monkeypatch.setenv("PHYPLAN_LLM_RETRY_BACKOFF_S", "0.01")
    unit = UnitSpec(agent="llm", entry_point="baselines.llm.agent:LLMAgent", task="Launch", contexts=2, trials=2,
                    trial_timeout_s=30.0, fit_timeout_s=60.0, results_root=str(tmp_path / "results"))
    result = json.loads(run_unit(unit).read_text())
    assert [context["status"] for context in result["contexts"]] == ["failed", "failed"]
    for context in result["contexts"]:
        assert f"every request to the LLM endpoint {url} failed" in context["error"]
        assert context["trials"] == []  # no random action was played in the LLM's name


def test_transcripts_are_only_written_where_asked(launch_env, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with FakeChatServer(default=lambda body: GOOD) as server:
        unsaved = LLMAgent(test_config(server, tmp_path, transcript_dir=""))
        play(unsaved, launch_env, trials=1)
        saved = LLMAgent(test_config(server, tmp_path, transcript_dir=""), transcript_dir=tmp_path / "unit")
        play(saved, launch_env, trials=1)
    assert unsaved.transcript_path is None and unsaved.diagnostics()["transcript"] is None
    assert [p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.json")] == [f"unit/llm/Launch/{SEED}.json"]


def test_under_the_harness_transcripts_go_beside_the_results_not_the_working_folder(tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    with FakeChatServer(default=lambda body: GOOD) as server:
        monkeypatch.setenv("OPENAI_BASE_URL", server.url)
        monkeypatch.setenv("PHYPLAN_LLM_MODEL", "test-model")
        unit = UnitSpec(agent="llm", entry_point="baselines.llm.agent:LLMAgent", task="Launch", contexts=1, trials=1,
                        trial_timeout_s=30.0, fit_timeout_s=60.0, results_root=str(tmp_path / "results"))
        path = run_unit(unit)
    context = json.loads(path.read_text())["contexts"][0]
    assert context["status"] == "ok"
    written = Path(context["diagnostics"]["transcript"])
    assert written.is_file() and written.is_relative_to(unit.agent_output_dir) and unit.agent_output_dir.parent == path.parent
    assert list(work.iterdir()) == []  # nothing in the working folder


@pytest.mark.parametrize("failure, drop_v1, message", [
    (http_error(401), False, "refused the request with HTTP 401"),
    (GOOD, True, "refused the request with HTTP 404"),  # a base URL without /v1 reaches no route
])
def test_configuration_errors_are_not_retried_and_say_what_to_check(launch_env, tmp_path, failure, drop_v1, message):
    with FakeChatServer([failure]) as server:
        base_url = server.url.removesuffix("/v1") if drop_v1 else server.url
        agent = LLMAgent(test_config(server, tmp_path, base_url=base_url))
        with pytest.raises(LLMEndpointError, match=f"{message}.*check the model name 'test-model'.*ends in /v1"):
            play(agent, launch_env, trials=1)
    assert len(server.requests) == (0 if drop_v1 else 1)  # no retries
    assert "refused the request" in transcript(agent)["trials"][0]["error"]


def test_not_json_is_a_configuration_error(launch_env, tmp_path):
    with FakeChatServer([raw(b"<html>Ollama is running</html>")]) as server:
        agent = LLMAgent(test_config(server, tmp_path))
        with pytest.raises(LLMEndpointError, match="not JSON; check that the base URL .* ending in /v1"):
            play(agent, launch_env, trials=1)


def test_completion_without_choices_is_an_empty_reply(launch_env, tmp_path):
    with FakeChatServer([raw(b'{"choices": []}'), GOOD]) as server:
        agent = LLMAgent(test_config(server, tmp_path))
        play(agent, launch_env, trials=1)
    assert transcript(agent)["trials"][0]["parse_errors"] == ["the reply was empty"]


def test_tools_variant_chooses_the_construction(launch_env, tmp_path):
    pendulum = {"tools": {"slot1": 11}, "controls": {"slot1_pendulum_plane": -0.99, "slot1_pendulum_release": 1.0}}
    wedge = {"tools": {"slot1": 3}, "controls": {"slot1_wedge_yaw": 0.5}}
    wedge_with_pendulum_controls = {"tools": {"slot1": 3}, "controls": {"slot1_pendulum_plane": -0.99}}
    script = [reply(json.dumps(pendulum)), reply(json.dumps(wedge_with_pendulum_controls)), reply(json.dumps(wedge))]
    with FakeChatServer(script) as server:
        agent = LLMToolsAgent(test_config(server, tmp_path, choose_tools=True))
        played = play(agent, launch_env, trials=2)
    (first, _, _), (second, _, _) = played
    assert first["tools"].tolist() == [11] and second["tools"].tolist() == [3]
    assert second["controls"][0] == 0.5
    assert '"tools": {"slot1": <tool option>}' in server.requests[0]["messages"][0]["content"]
    assert "the controls must be exactly slot1_wedge_yaw (missing slot1_wedge_yaw; unexpected slot1_pendulum_plane)" \
        in server.requests[2]["messages"][-1]["content"]
    first_feedback = server.requests[1]["messages"][-1]["content"]
    assert first_feedback.startswith("Trial 1 result: slot1 = tool 11; slot1_pendulum_plane = -0.9900")
    assert agent.transcript_path == tmp_path / "llm-tools" / "Launch" / f"{SEED}.json"


def test_tools_variant_falls_back_to_a_random_construction(launch_env, tmp_path):
    with FakeChatServer(default=lambda body: reply("no idea")) as server:
        agent = LLMToolsAgent(test_config(server, tmp_path, choose_tools=True, max_reply_retries=0))
        actions = [play(agent, launch_env, trials=1, seed=seed)[0][0] for seed in range(8)]
    assert len({int(action["tools"][0]) for action in actions}) > 1  # not pinned to the reference construction
    assert transcript(agent)["trials"][0]["fallback"] == "1 reply could not be used"


def test_harness_runs_the_agent_from_the_environment(tmp_path, monkeypatch):
    """The way phyplan-eval runs it: built with no arguments in the harness's agent process, configured by env vars."""
    with FakeChatServer(default=lambda body: GOOD) as server:
        monkeypatch.setenv("OPENAI_BASE_URL", server.url)
        monkeypatch.setenv("PHYPLAN_LLM_MODEL", "test-model")
        monkeypatch.setenv("PHYPLAN_LLM_RETRY_BACKOFF_S", "0.01")
        monkeypatch.setenv("PHYPLAN_LLM_TRANSCRIPT_DIR", str(tmp_path / "transcripts"))
        unit = UnitSpec(agent="llm", entry_point="baselines.llm.agent:LLMAgent", task="Launch", contexts=2, trials=2,
                        trial_timeout_s=30.0, fit_timeout_s=60.0, results_root=str(tmp_path / "results"))
        result = json.loads(run_unit(unit).read_text())
    assert [context["status"] for context in result["contexts"]] == ["ok", "ok"]
    assert result["capabilities"]["chooses_tools"] is False
    for context in result["contexts"]:
        assert [trial["controls"][1:3] for trial in context["trials"]] == [[-0.99, 0.9]] * len(context["trials"])
        saved = json.loads((tmp_path / "transcripts" / "llm" / "Launch" / f"{context['agent_seed']}.json").read_text())
        assert context["agent_seed"] == agent_seed(0, "Launch", "test", context["index"])
        assert [record["fallback"] for record in saved["trials"]] == [None] * len(context["trials"])
    assert len(server.requests) == sum(len(context["trials"]) for context in result["contexts"])
