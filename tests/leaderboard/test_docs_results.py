"""benchmarks/results_tables.py: the generated result blocks of docs/phyplan.md and docs/baselines.md."""
import pytest

from benchmarks import results_tables
from phyplan_agents.eval.registry import AgentSpec
from phyplan_agents.leaderboard.presets import COMMITTED_ROOT
from tests.support.synthetic_results import context, write_unit

#: One PhyPlan agent and one baseline, by entry point (what decides the page).
AGENTS = [AgentSpec("phyplan", "phyplan_agents.phyplan.agent:PhyPlanAgent", "ours", paper_name="PhyPlan"),
          AgentSpec("mbpo", "baselines.mbpo:MBPOAgent", "a baseline", paper_name="MBPO")]


def test_each_page_shows_its_agents_from_the_result_files(tmp_path):
    write_unit(tmp_path, "phyplan", "Launch", [context(0, [0.95]), context(1, [0.5, 0.8])], paper_name="PhyPlan",
               chooses_tools=True)
    write_unit(tmp_path, "mbpo", "Launch", [context(0, [0.6]), context(1, [0.2])], paper_name="MBPO")
    rows, tasks = results_tables.collect_rows(AGENTS, tmp_path)
    phyplan = results_tables.block("docs/phyplan.md", rows, tasks, AGENTS)
    assert "Spillway" not in phyplan  # the held-out tasks are the README's generalisation table
    ours = [line for line in phyplan.splitlines() if line.startswith("| phyplan | chooses | ideal |")]
    assert len(ours) == 1 and "| 0.12 ± 0.07 [0.05] |" in ours[0]  # regrets 0.05 and 0.2: mean 0.125, SE 0.075
    assert "| phyplan | ideal | – | 50 % |" in phyplan  # Bounce not run; one of two Launch contexts reached the goal
    assert "mbpo" not in phyplan.lower()  # neither the baseline's row nor a paper-only "MBPO" row
    baseline_page = results_tables.block("docs/baselines.md", rows, tasks, AGENTS)
    assert "| mbpo |" in baseline_page and "| phyplan |" not in baseline_page
    assert "(no fit recorded yet)" in baseline_page  # synthetic units record no fit


def test_a_page_without_its_markers_is_an_error():
    with pytest.raises(ValueError, match="docs/x.md must hold the lines"):
        results_tables.replace_block("no markers here", "table\n", "docs/x.md")


def test_the_committed_pages_equal_the_committed_results():
    if not any((results_tables.REPO / COMMITTED_ROOT).glob("**/seed*.json")):
        pytest.skip("no committed results yet (leaderboard_results/): nothing to compare the pages with")
    assert results_tables.main(["--check"]) == 0
