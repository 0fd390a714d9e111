"""Result files: fixed paths, atomic writes, skip-existing, --force, and resuming an interrupted unit."""
import json
import os

import pytest

from phyplan_agents import UnitSpec, run_sweep, run_unit
from phyplan_agents.eval import harness, results
from phyplan_agents.eval.harness import SweepError

RANDOM = "baselines.random_agent:RandomAgent"


def random_unit(root, **options) -> UnitSpec:
    return UnitSpec(**{"agent": "random", "entry_point": RANDOM, "task": "Launch", "contexts": 2,
                       "trials": 2, "results_root": str(root), **options})


def without_timing(data):
    return [{**{k: v for k, v in c.items() if not k.endswith("_s")},
             "trials": [{k: v for k, v in t.items() if not k.endswith("_s")} for t in c["trials"]]}
            for c in data["contexts"]]


def test_result_path_is_fixed_by_split_agent_task_and_seed(tmp_path):
    unit = random_unit(tmp_path, split="dev", seed=3)
    assert unit.path == tmp_path / "dev" / "random" / "Launch" / "seed3.json"
    assert run_unit(unit) == unit.path and unit.path.exists()
    assert not results.partial_dir(unit.path).exists()  # assembled, then tidied away


def test_atomic_write_leaves_no_partial_file_when_writing_fails(tmp_path):
    path = tmp_path / "unit.json"
    results.write_json_atomic(path, {"before": 1})
    with pytest.raises(TypeError, match="object is not JSON serialisable"):
        results.write_json_atomic(path, {"regret": 0.5, "bad": object()})  # fails halfway through the dump
    assert json.loads(path.read_text()) == {"before": 1}
    assert os.listdir(tmp_path) == ["unit.json"]  # no temporary file left behind


def test_reruns_skip_finished_units_and_force_redoes_them(tmp_path, monkeypatch):
    unit = random_unit(tmp_path)
    run_unit(unit)
    first = unit.path.read_text()
    played = []
    original = harness._play_context
    monkeypatch.setattr(harness, "_play_context", lambda *args: played.append(args[-1]) or original(*args))
    run_sweep([unit], progress=False)
    assert played == [] and unit.path.read_text() == first
    run_sweep([unit], force=True, progress=False)
    assert played == [0, 1]
    assert without_timing(results.read_json(unit.path)) == without_timing(json.loads(first))


def test_an_interrupted_unit_resumes_at_the_next_context(tmp_path, monkeypatch):
    reference = results.read_json(run_unit(random_unit(tmp_path / "straight", contexts=3)))
    unit = random_unit(tmp_path / "interrupted", contexts=3)
    original = harness._play_context
    played = []

    def interrupt_at_third_context(session, env, unit, index):
        if index == 2:
            raise KeyboardInterrupt
        played.append(index)
        return original(session, env, unit, index)

    monkeypatch.setattr(harness, "_play_context", interrupt_at_third_context)
    with pytest.raises(KeyboardInterrupt):
        run_unit(unit)
    assert not unit.path.exists()
    assert sorted(p.name for p in results.partial_dir(unit.path).glob("context*")) == \
        ["context0000.json", "context0001.json"]
    monkeypatch.setattr(harness, "_play_context", lambda *args: played.append(args[-1]) or original(*args))
    run_unit(unit)
    assert played == [0, 1, 2]  # the rerun played only the context that was lost
    assert without_timing(results.read_json(unit.path)) == without_timing(reference)


def test_asking_for_more_contexts_extends_a_finished_unit(tmp_path):
    run_unit(random_unit(tmp_path, contexts=1))
    extended = results.read_json(run_unit(random_unit(tmp_path, contexts=2)))
    fresh = results.read_json(run_unit(random_unit(tmp_path / "fresh", contexts=2)))
    assert without_timing(extended) == without_timing(fresh)


def test_results_of_another_configuration_are_not_mixed_in(tmp_path):
    run_unit(random_unit(tmp_path, trials=2))
    other_budget = random_unit(tmp_path, trials=3)
    with pytest.raises(ValueError, match=r"another configuration \(trials: stored 2, requested 3\).*--force"):
        run_unit(other_budget)
    fine = random_unit(tmp_path, task="Bounce")
    with pytest.raises(SweepError, match=r"(?s)1 unit.*random/Launch/seed0: ValueError") as caught:
        run_sweep([other_budget, fine], progress=False)
    assert list(caught.value.failures) == [other_budget]
    assert fine.path.exists()  # the sweep went on


def test_a_sweep_submits_the_units_that_train_first_and_returns_its_files_in_order(tmp_path, monkeypatch):
    units = [random_unit(tmp_path, task=task, fit_budget=budget)
             for task, budget in (("Launch", 0), ("Slide", 5), ("Bounce", 0), ("Bridge", 5))]
    started = []
    monkeypatch.setattr(harness, "run_unit", lambda unit, *args: started.append(unit.task) or unit.path)
    assert run_sweep(units, progress=False) == [unit.path for unit in units]
    assert started == ["Slide", "Bridge", "Launch", "Bounce"]
