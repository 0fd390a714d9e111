"""A third-party agent in a package of its own reaches both CLIs by entry-point name and as module:Class."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

AGENT_MODULE = '''
"""Mid-range controls on the reference construction, every trial."""
from phyplan_agents import Agent, AgentCapabilities, AgentSpec, ConstructionControls


class ConstantAgent(Agent):
    """Mid-range controls on the task's reference construction."""

    capabilities = AgentCapabilities(chooses_tools=False)

    def reset(self, task, obs, seed):
        self.controls = ConstructionControls(task)

    def act(self, obs):
        return self.controls.action(0.5 * (self.controls.low + self.controls.high))


CONSTANT = AgentSpec("constant", "phyplan_constant:ConstantAgent", summary="mid-range controls, every trial")
'''


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The package as an installer leaves it: the module and a .dist-info with the entry point."""
    site = tmp_path_factory.mktemp("site")
    (site / "phyplan_constant.py").write_text(AGENT_MODULE)
    info = site / "phyplan_constant-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: phyplan-constant\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text("[phyplan.agents]\nconstant = phyplan_constant:CONSTANT\n")
    return site


EVALUATE, LEADERBOARD = "phyplan_agents.eval.evaluate", "phyplan_agents.leaderboard"


def cli(site: Path, module: str, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(site)]))
    done = subprocess.run([sys.executable, "-m", module, *args], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done


def test_a_third_party_agent_runs_by_name_and_by_class_path_and_is_collected(site, tmp_path):
    common = ["--contexts", "1", "--trials", "1", "--results", str(tmp_path), "--no-progress"]
    by_name = cli(site, EVALUATE, "--agent", "constant", "--task", "launch", *common)
    assert "constant" in by_name.stdout and "regret after 1 trials" in by_name.stdout
    assert "+- nan" not in by_name.stdout  # one context: no spread to show
    # The class path and the spec's path are the registered agent: one results folder, however it is named.
    cli(site, EVALUATE, "--agents", "phyplan_constant:ConstantAgent", "--tasks", "phyplan/Launch-v0", "--seeds", "1",
        *common)
    cli(site, EVALUATE, "--agents", "phyplan_constant:CONSTANT", "--tasks", "Launch", "--seeds", "2", *common)
    agents = tmp_path / "realistic" / "test"  # the default setting, the quick leaderboard's
    assert sorted(path.name for path in agents.iterdir()) == ["constant"]
    assert sorted(path.name for path in (agents / "constant" / "Launch").glob("*.json")) == \
        ["seed0.json", "seed1.json", "seed2.json"]

    cli(site, LEADERBOARD, "--agents", "constant", "--tasks", "Launch", "--out", str(tmp_path / "run"), *common)
    assert "| constant |" in (tmp_path / "run" / "leaderboard.md").read_text()
    # An unregistered class (here: the same one under another module name) is shown because it has results.
    (site / "phyplan_constant_copy.py").write_text(AGENT_MODULE)
    cli(site, EVALUATE, "--agents", "phyplan_constant_copy:ConstantAgent", "--tasks", "Launch", *common)
    collected = cli(site, LEADERBOARD, "--collect", "--tasks", "Launch", "--contexts", "1", "--results",
                    str(tmp_path), "--out", str(tmp_path / "collected"))
    assert "the realistic setting: 2 agent(s)" in collected.stdout and "the ideal setting: none" in collected.stdout
    table = (tmp_path / "collected" / "leaderboard.md").read_text()
    assert "| constant |" in table and "| phyplan_constant_copy.ConstantAgent |" in table
