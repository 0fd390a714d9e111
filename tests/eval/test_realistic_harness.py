"""The harness in the realistic setting: envs of the unit's setting that play every trial, contexts
reset with a seed of their own, results kept apart per setting."""
import argparse

import numpy as np
import pytest

from phyplan_agents.eval import results
from phyplan_agents.eval.agent_process import CountedEnvFactory
from phyplan_agents.eval.cli import add_run_arguments, units_for
from phyplan_agents.eval.contexts import CONTEXT_SEED, agent_seed, context_env_seed
from phyplan_agents.eval.harness import UnitSpec, run_unit
from phyplan_agents.eval.registry import get_agent
from phyplan_envs.realism import resolve_setting
from tests.eval.test_harness import MidRangeAgent


def _unit(tmp_path, **options) -> UnitSpec:
    options = {"agent": "mid", "entry_point": MidRangeAgent, "task": "Launch", "contexts": 1, "trials": 2,
               "results_root": str(tmp_path), **options}
    return UnitSpec(**options)


@pytest.mark.parametrize("setting", ["ideal", "realistic"])
def test_a_units_env_has_its_setting_and_plays_every_trial(tmp_path, setting):
    env = _unit(tmp_path, setting=setting).make_env().unwrapped
    assert env.realism == resolve_setting(setting)
    assert not env.terminate_on_success and env.max_trials == 2


def test_results_are_kept_apart_per_setting(tmp_path):
    ideal, realistic = _unit(tmp_path), _unit(tmp_path, setting="realistic")
    assert ideal.path != realistic.path
    assert ideal.path == tmp_path / "test" / "mid" / "Launch" / "seed0.json"
    assert realistic.path == tmp_path / "realistic" / "test" / "mid" / "Launch" / "seed0.json"
    assert realistic.header()["setting"] == "realistic"
    with pytest.raises(ValueError, match="'noisy'"):
        _unit(tmp_path, setting="noisy")


def test_each_context_has_its_own_env_seed():
    seeds = {context_env_seed(task, split, index) for task in ("Launch", "Slide") for split in ("dev", "test")
             for index in range(3)}
    assert len(seeds) == 12
    assert context_env_seed("Launch", "test", 0) == context_env_seed("Launch", "test", 0)
    assert context_env_seed("Launch", "test", 0) != agent_seed(CONTEXT_SEED, "Launch", "test", 0)


def test_a_realistic_unit_is_reproducible_and_records_what_ran(tmp_path):
    unit = _unit(tmp_path, setting="realistic")
    first = results.read_json(run_unit(unit))["contexts"][0]
    again = results.read_json(run_unit(unit, force=True))["contexts"][0]
    assert [t["outcome"] for t in first["trials"]] == [t["outcome"] for t in again["trials"]]
    assert len(first["trials"]) == unit.trials
    for trial in first["trials"]:
        assert not np.array_equal(trial["executed_controls"], trial["controls"])


def test_the_cli_setting_option_reaches_the_units(capsys):
    parser = argparse.ArgumentParser()
    add_run_arguments(parser, contexts=1)
    assert parser.parse_args([]).setting == "realistic"  # the quick leaderboard preset's
    (unit,) = units_for(parser.parse_args(["--setting", "ideal"]), [get_agent("random")], ["Launch"])
    assert unit.setting == "ideal" and unit.make_env().unwrapped.realism == resolve_setting("ideal")
    with pytest.raises(SystemExit):
        parser.parse_args(["--setting", "noisy"])
    assert "noisy" in capsys.readouterr().err


def test_training_envs_are_of_the_units_setting(tmp_path):
    make_env = CountedEnvFactory("phyplan/Launch-v0", str(tmp_path / "counter"), "realistic")
    assert make_env(max_trials=2).unwrapped.realism == resolve_setting("realistic")
    with pytest.raises(ValueError, match="actuation_noise"):
        make_env(actuation_noise=0.0)
