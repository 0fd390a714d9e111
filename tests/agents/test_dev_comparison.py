"""benchmarks/robust_dev_table.py --against: each agent's dev results before and after a code change, paired."""
import json

import pytest

from benchmarks.robust_dev_table import compare_runs, main
from phyplan_agents.eval import results


def _write(root, regrets, controls, seconds, agent="phyplan"):
    path = results.unit_path(results.setting_root(root, "realistic"), "dev", agent, "Launch", 0)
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
    # Two contexts tie and drop out: one pair, higher after, leaves p = 1/2 for "higher" and 1 for "lower".
    assert row["p_higher"] == pytest.approx(0.5) and row["p_lower"] == pytest.approx(1.0)


def test_against_prints_one_table_per_agent(tmp_path, capsys):
    for agent in ("phyplan", "phyplan-noadapt"):
        _write(tmp_path / "before", [0.1, 0.2, 0.3], [0.5, 0.6, 0.7], seconds=3.0, agent=agent)
        _write(tmp_path / "after", [0.0, 0.1, 0.2], [0.4, 0.6, 0.7], seconds=1.0, agent=agent)
    main(["--results", str(tmp_path / "after"), "--against", str(tmp_path / "before"),
          "--agents", "phyplan", "phyplan-noadapt"])
    out = capsys.readouterr().out
    assert out.count("before / after, paired over the contexts both played") == 2
    launch = [line for line in out.splitlines() if line.startswith("| Launch | 3 |")]
    # Every context 0.1 lower: the smallest p three pairs allow (2^-3) one way, 1 the other.
    assert len(launch) == 2 and all("| -0.1000 ± 0.0000 | 0.1000 | 0.125 | 1.000 | 2 / 3 |" in line for line in launch)
    with pytest.raises(SystemExit, match="phyplan-robust has no task with dev results in both"):
        main(["--results", str(tmp_path / "after"), "--against", str(tmp_path / "before"), "--agents", "phyplan-robust"])


def test_it_refuses_runs_without_a_common_context(tmp_path):
    _write(tmp_path / "before", [], [], seconds=1.0)
    _write(tmp_path / "after", [0.1], [0.5], seconds=1.0)
    with pytest.raises(ValueError, match="no context of phyplan"):
        compare_runs(tmp_path / "after", tmp_path / "before", "phyplan", ["Launch"])
