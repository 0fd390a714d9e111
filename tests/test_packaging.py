"""Packaging: one version everywhere, and the ``python -m`` entry points print a usable start."""
from __future__ import annotations

import configparser
import json
import pathlib
import re
import runpy

import pytest

import phyplan_agents
import phyplan_envs
from phyplan_envs._version import MUJOCO_VERSION, __version__

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_setup_cfg_reads_the_single_version():
    config = configparser.ConfigParser()
    config.read(ROOT / "setup.cfg")
    assert config["metadata"]["version"] == "attr: phyplan_envs._version.__version__"
    assert phyplan_envs.__version__ == phyplan_agents.__version__ == __version__
    assert re.fullmatch(r"\d+\.\d+\.\d+", __version__), __version__


def test_the_install_pins_the_mujoco_release_the_numbers_are_defined_on():
    """A fresh install must get the MuJoCo the calibration was fitted on and the results were recorded with."""
    config = configparser.ConfigParser()
    config.read(ROOT / "setup.cfg")
    requirements = config["options"]["install_requires"].split()
    assert f"mujoco=={MUJOCO_VERSION}" in requirements
    calibration = json.loads((ROOT / "phyplan_envs/data/contact_calibration.json").read_text())
    assert calibration["mujoco_version"] == MUJOCO_VERSION
    recorded = {json.loads(path.read_text())["run"]["software"]["mujoco"]
                for path in (ROOT / "leaderboard_results").rglob("seed*.json")}
    assert recorded <= {MUJOCO_VERSION}, recorded
    for page in ("README.md", "docs/tasks.md"):
        assert f"MuJoCo {MUJOCO_VERSION}" in (ROOT / page).read_text(), page


def test_citation_and_changelog_name_the_version():
    citation = (ROOT / "CITATION.cff").read_text()
    assert re.search(rf"^version: {re.escape(__version__)}$", citation, re.MULTILINE)
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert f"## [{__version__}]" in changelog


@pytest.mark.parametrize("package", ["phyplan_envs", "phyplan_agents"])
def test_python_dash_m_prints_the_way_in(package, capsys):
    runpy.run_module(package, run_name="__main__")
    printed = capsys.readouterr().out
    assert printed.startswith(f"{package} {__version__}: ")
    if package == "phyplan_envs":
        assert all(env_id in printed for env_id in phyplan_envs.ENV_IDS)
    else:
        assert all(name in printed for name in phyplan_agents.agent_names())
    assert "docs/" in printed
