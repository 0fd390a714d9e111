"""The agent's configuration and its hash: stable, blind to locations and secrets, and held to by a
resumed unit."""
import dataclasses
import json

import pytest

from phyplan_agents import UnitSpec, run_unit
from phyplan_agents.eval import configuration


@dataclasses.dataclass(frozen=True)
class Search:
    depth: int = 20


@dataclasses.dataclass(frozen=True)
class Config:
    search: Search = Search()
    beta: float = 0.5
    cache_dir: str = "/tmp/somewhere"
    api_key: str = "sk-secret"


class Configured:
    config = Config()


def test_the_configuration_hash_is_stable_and_sees_what_changes_behaviour():
    config = configuration.agent_config(Configured())
    assert config == {"search": {"depth": 20}, "beta": 0.5, "cache_dir": "/tmp/somewhere", "api_key": "<set>"}
    base = configuration.configuration_hash("m:A", config, 1000)
    assert base == configuration.configuration_hash("m:A", json.loads(json.dumps(config)), 1000)  # after a file
    assert len(base) == configuration.HASH_LENGTH
    assert base != configuration.configuration_hash("m:A", config, 200)  # the fit budget counts
    assert base != configuration.configuration_hash("m:A", {**config, "search": {"depth": 21}}, 1000)
    assert base != configuration.configuration_hash("m:B", config, 1000)
    assert base == configuration.configuration_hash("m:A", {**config, "cache_dir": "/elsewhere"}, 1000)  # a location
    assert configuration.agent_config(object()) is None


def test_a_resumed_unit_refuses_an_agent_whose_configuration_changed(tmp_path):
    unit = UnitSpec(agent="random", entry_point="baselines.random_agent:RandomAgent", task="Launch", contexts=1,
                    trials=1, results_root=str(tmp_path))
    data = json.loads(run_unit(unit).read_text())
    assert data["configuration"]["hash"] == unit.configuration(None)["hash"]
    data["configuration"]["hash"] = "0123456789ab"  # as if it had been built with another config
    unit.path.write_text(json.dumps(data))
    with pytest.raises(configuration.ConfigurationMismatch, match="0123456789ab"):
        run_unit(dataclasses.replace(unit, contexts=2))


def test_the_weights_an_agent_loads_are_recorded_and_hashed(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first, moved = tmp_path / "a" / "skill.pt", tmp_path / "b" / "skill.pt"
    first.write_bytes(b"trained once")
    moved.write_bytes(b"trained once")
    record = configuration.weights_record([first])
    assert set(record) == {"files", "digest"} and set(record["files"]) == {"skill.pt"}
    assert configuration.weights_record([moved]) == record  # where the package is installed does not count
    assert configuration.weights_record([]) is None
    config = configuration.agent_config(Configured())
    without = configuration.configuration_hash("m:A", config, 0)
    assert without == configuration.configuration_hash("m:A", config, 0, None)  # agents without weights: as before
    with_weights = configuration.configuration_hash("m:A", config, 0, record)
    assert with_weights != without
    moved.write_bytes(b"trained again")
    assert configuration.configuration_hash("m:A", config, 0, configuration.weights_record([moved])) != with_weights
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        configuration.weights_record([tmp_path / "missing.pt"])
    with pytest.raises(ValueError, match="distinct names"):
        configuration.weights_record([first, moved])


def test_phyplan_records_the_digest_of_its_shipped_skills():
    pytest.importorskip("torch")
    from phyplan_agents.phyplan.agent import PhyPlanAgent
    from phyplan_agents.phyplan.pinn.storage import SKILL_FILES

    record = configuration.weights_record(PhyPlanAgent().weights())
    assert sorted(record["files"]) == sorted(SKILL_FILES)
