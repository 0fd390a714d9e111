"""benchmarks/robust_dev_table.py --compare: one agent's dev results before and after a code change, paired."""
import json

import pytest

from benchmarks.robust_dev_table import compare_runs
from phyplan_agents.eval import results


def _write(root, regrets, controls, seconds):
    path = results.unit_path(results.setting_root(root, "realistic"), "dev", "phyplan", "Launch", 0)
    path.parent.mkdir(parents=True)
    contexts = [{"index": index, "reset_s": seconds, "agent_cpu_s": seconds / 2,
                 "trials": [{"tools": [1], "controls": [control], "regret": regret, "act_s": 0.0, "observe_s": 0.5}]}
                for index, (regret, control) in enumerate(zip(regrets, controls))]
    path.write_text(json.dumps({"contexts": contexts}))


def test_it_pairs_contexts_counts_identical_ones_and_times_both(tmp_path):
    _write(tmp_path / "before", [0.1, 0.2, 0.3], [0.5, 0.6, 0.7], seconds=3.0)
    _write(tmp_path / "after", [0.1, 0.2, 0.5], [0.5, 0.6, 0.9], seconds=1.0)
    (row,) = compare_runs(tmp_path / "after", tmp_path / "before", "phyplan", ["Launch"])
    assert row["contexts"] == 3 and row["identical"] == 2
    assert row["difference"] == pytest.approx(0.2 / 3) and row["largest"] == pytest.approx(0.2)
    assert row["wall_before"] == pytest.approx(3.5) and row["wall_after"] == pytest.approx(1.5)
    assert row["cpu_before"] == pytest.approx(1.5) and row["cpu_after"] == pytest.approx(0.5)


def test_it_refuses_runs_without_a_common_context(tmp_path):
    _write(tmp_path / "before", [], [], seconds=1.0)
    _write(tmp_path / "after", [0.1], [0.5], seconds=1.0)
    with pytest.raises(ValueError, match="no context of phyplan"):
        compare_runs(tmp_path / "after", tmp_path / "before", "phyplan", ["Launch"])
