"""The committed results are what the harness plays: a rerun of committed units gives their goals and
trials bit for bit (on the MuJoCo release that recorded them)."""
import json
from pathlib import Path

import mujoco
import pytest

from phyplan_agents import UnitSpec, get_agent, run_unit
from tests.support.mujoco_version import recorded_with

COMMITTED = Path(__file__).resolve().parents[2] / "leaderboard_results"
#: What a trial is, apart from the time it took: the fields a rerun must reproduce.
TRIAL_FIELDS = ("trial", "tools", "controls", "executed_controls", "reward", "regret", "success", "outcome", "event",
                "invalid", "clipped")
#: Cheap units of the paper preset: the random agent trains nothing and plays in milliseconds. The
#: realistic setting's physics is slower, so only its first contexts are rerun (each context has
#: its own seeds, so they do not depend on the others).
UNITS = [("test/random/Launch/seed0.json", None), ("realistic/test/random/Launch/seed0.json", 6)]


def committed(relative: str) -> dict:
    return json.loads((COMMITTED / relative).read_text())


def recorded_mujoco() -> str:
    """The MuJoCo release that recorded the first of :data:`UNITS` committed so far; before the frozen
    rerun has committed any, the installed one (each test then skips for its missing unit)."""
    for relative, _ in UNITS:
        if (COMMITTED / relative).exists():
            return committed(relative)["run"]["software"]["mujoco"]
    return mujoco.__version__


def rerun_of(data: dict, contexts: int, root: Path) -> dict:
    """``data``'s unit, rebuilt from what its file records, played again into ``root``."""
    header = data["header"]
    spec = get_agent(header["agent"])
    assert data["configuration"]["spec"]["entry_point"] == spec.entry_point
    unit = UnitSpec(agent=spec.name, entry_point=spec.entry_point, task=header["task"], split=header["split"],
                    seed=header["seed"], contexts=contexts, trials=header["trials"], fit_budget=header["fit_budget"],
                    results_root=str(root), setting=header["setting"], test_seed=header["context_seed"], spec=spec,
                    preset_record=data["preset"])
    assert unit.header() == header
    return json.loads(run_unit(unit).read_text())


@pytest.mark.parametrize("relative, contexts", UNITS)
@recorded_with(recorded_mujoco(),
               instead="a rerun may differ in its trials, and the calibration-law tests (tests/envs/test_contacts.py, "
                       "test_physics_laws.py) are what holds")
def test_a_rerun_of_a_committed_unit_gives_its_trials_bit_for_bit(relative, contexts, tmp_path):
    if not (COMMITTED / relative).exists():
        pytest.skip(f"{relative} is not committed yet: the frozen rerun commits its units as they finish")
    data = committed(relative)
    assert data["run"]["software"]["mujoco"] == recorded_mujoco()
    expected = data["contexts"][:contexts]
    rerun = rerun_of(data, len(expected), tmp_path)
    assert rerun["preset"] == data["preset"]
    assert [context["goal"] for context in rerun["contexts"]] == [context["goal"] for context in expected]
    assert [context["status"] for context in rerun["contexts"]] == ["ok"] * len(expected)
    for played, recorded in zip(rerun["contexts"], expected):
        assert [[trial[field] for field in TRIAL_FIELDS] for trial in played["trials"]] == \
            [[trial[field] for field in TRIAL_FIELDS] for trial in recorded["trials"]], f"context {recorded['index']}"
