"""LLM configuration: environment variables, validation with clear errors, availability for the leaderboard."""
import pytest

from baselines.llm.agent import LLMAgent, LLMToolsAgent, make_llm_agent
from baselines.llm.config import NO_ENDPOINT_REASON, LLMConfig, endpoint_availability
from phyplan_agents.leaderboard.aggregate import collect
from phyplan_agents.eval.registry import AgentSpec

LLM_VARIABLES = ("OPENAI_BASE_URL", "OPENAI_API_KEY", "OPENAI_MODEL", "PHYPLAN_LLM_MODEL", "PHYPLAN_LLM_BASE_URL",
                 "PHYPLAN_LLM_API_KEY", "PHYPLAN_LLM_TEMPERATURE", "PHYPLAN_LLM_MAX_TOKENS", "PHYPLAN_LLM_TIMEOUT")


@pytest.fixture(autouse=True)
def no_llm_environment(monkeypatch):
    for name in LLM_VARIABLES:
        monkeypatch.delenv(name, raising=False)


def test_standard_variables():
    config = LLMConfig.from_env(environ={"OPENAI_BASE_URL": "http://127.0.0.1:8000/v1", "OPENAI_MODEL": "qwen",
                                         "OPENAI_API_KEY": "sk-test"})
    assert (config.base_url, config.model, config.api_key) == ("http://127.0.0.1:8000/v1", "qwen", "sk-test")
    assert config.is_configured and not config.choose_tools


def test_phyplan_variables_win_and_set_every_field():
    config = LLMConfig.from_env(choose_tools=True, environ={
        "OPENAI_MODEL": "gpt-4o-mini", "PHYPLAN_LLM_MODEL": "llama3.1:8b", "OPENAI_API_KEY": "sk-test",
        "PHYPLAN_LLM_TEMPERATURE": "0.2", "PHYPLAN_LLM_MAX_TOKENS": "512", "PHYPLAN_LLM_MAX_REPLY_RETRIES": "4",
        "PHYPLAN_LLM_TRANSCRIPT_DIR": "/tmp/t", "PHYPLAN_LLM_CHOOSE_TOOLS": "1"})
    assert (config.model, config.temperature, config.max_tokens, config.max_reply_retries, config.transcript_dir) == \
        ("llama3.1:8b", 0.2, 512, 4, "/tmp/t")
    assert config.choose_tools  # the variant decides, not PHYPLAN_LLM_CHOOSE_TOOLS
    assert "api_key" not in config.public_dict()


def test_hosted_openai_needs_only_key_and_model():
    assert LLMConfig.from_env(environ={"OPENAI_API_KEY": "sk-test", "OPENAI_MODEL": "gpt-4o-mini"}).is_configured


@pytest.mark.parametrize("environ", [{}, {"OPENAI_BASE_URL": "http://127.0.0.1:8000/v1"}, {"OPENAI_MODEL": "qwen"},
                                     {"OPENAI_API_KEY": "sk-test"}])
def test_unconfigured(environ, monkeypatch):
    for name, value in environ.items():
        monkeypatch.setenv(name, value)
    assert not LLMConfig.from_env().is_configured
    assert endpoint_availability() == (False, NO_ENDPOINT_REASON)
    with pytest.raises(ValueError, match=f"{NO_ENDPOINT_REASON}: set PHYPLAN_LLM_MODEL"):
        LLMAgent()


def test_leaderboard_row_says_why_it_is_not_run(tmp_path, monkeypatch):
    # The agent's registry entry; the leaderboard writes "not run: <reason>" for an unavailable agent.
    spec = AgentSpec("llm", "baselines.llm.agent:LLMAgent", "LLM", paper_name="LLM", requires=("openai",),
                     availability="baselines.llm.config:endpoint_availability")
    row, = collect(tmp_path, "test", [spec], ["Launch"], seeds=[0], contexts=1, paper_only_rows=False)
    assert row.status == row.cells["Launch"].status == "not run: no LLM endpoint configured"
    monkeypatch.setenv("OPENAI_BASE_URL", "http://127.0.0.1:9/v1")
    monkeypatch.setenv("PHYPLAN_LLM_MODEL", "qwen")
    row, = collect(tmp_path, "test", [spec], ["Launch"], seeds=[0], contexts=1, paper_only_rows=False)
    assert row.status == "ok"  # available: the row waits for results


@pytest.mark.parametrize("environ, message", [
    ({"PHYPLAN_LLM_TEMPERATURE": "hot"}, "PHYPLAN_LLM_TEMPERATURE='hot' is not a valid float"),
    ({"PHYPLAN_LLM_MAX_RETRIES": "2.5"}, "PHYPLAN_LLM_MAX_RETRIES='2.5' is not a valid int"),
    ({"PHYPLAN_LLM_TEMPERATURE": "3"},
     r"PHYPLAN_LLM_TEMPERATURE='3': LLMConfig.temperature must be a number in \[0, 2\], got 3.0"),
    ({"OPENAI_BASE_URL": "localhost:8000/v1"},
     "OPENAI_BASE_URL='localhost:8000/v1': LLMConfig.base_url must start with http:// or https://"),
    ({"PHYPLAN_LLM_TIMEOUT": "0"}, "PHYPLAN_LLM_TIMEOUT='0': LLMConfig.timeout must be a positive number, got 0.0"),
    ({"PHYPLAN_LLM_MAX_TOKENS": "0"},
     "PHYPLAN_LLM_MAX_TOKENS='0': LLMConfig.max_tokens must be a positive integer or None"),
    ({"PHYPLAN_LLM_MAX_REPLY_RETRIES": "-1"}, "max_reply_retries must be a non-negative integer, got -1"),
])
def test_bad_values_are_named(environ, message):
    with pytest.raises(ValueError, match=message):
        LLMConfig.from_env(environ=environ)


@pytest.mark.parametrize("settings, message", [
    ({"temperature": -0.1}, r"LLMConfig.temperature must be a number in \[0, 2\], got -0.1"),
    ({"max_retries": 1.5}, "LLMConfig.max_retries must be a non-negative integer, got 1.5"),
    ({"retry_backoff_s": -1.0}, "LLMConfig.retry_backoff_s must be a non-negative number, got -1.0"),
    ({"act_deadline_s": 0.0}, "LLMConfig.act_deadline_s must be a positive number, got 0.0"),
])
def test_bad_fields_are_named(settings, message):
    with pytest.raises(ValueError, match=message):
        LLMConfig(model="m", base_url="http://127.0.0.1:9/v1", **settings)


def test_bad_configuration_makes_the_agent_unavailable(monkeypatch):
    monkeypatch.setenv("PHYPLAN_LLM_TEMPERATURE", "hot")
    available, reason = endpoint_availability()
    assert not available and reason.startswith("bad LLM configuration: PHYPLAN_LLM_TEMPERATURE='hot'")


def test_variant_follows_choose_tools():
    config = LLMConfig(model="m", base_url="http://127.0.0.1:9/v1")
    assert type(make_llm_agent(config)) is LLMAgent
    tools_config = LLMConfig(model="m", base_url="http://127.0.0.1:9/v1", choose_tools=True)
    assert type(make_llm_agent(tools_config)) is LLMToolsAgent
    assert LLMToolsAgent.capabilities.chooses_tools and not LLMAgent.capabilities.chooses_tools
    with pytest.raises(ValueError, match="choose_tools=True does not match LLMAgent"):
        LLMAgent(tools_config)
