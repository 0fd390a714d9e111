"""Packaging: one version everywhere, and the ``python -m`` entry points print a usable start."""
from __future__ import annotations

import configparser
import pathlib
import re
import runpy

import pytest

import phyplan_agents
import phyplan_envs
from phyplan_envs._version import __version__

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_setup_cfg_reads_the_single_version():
    config = configparser.ConfigParser()
    config.read(ROOT / "setup.cfg")
    assert config["metadata"]["version"] == "attr: phyplan_envs._version.__version__"
    assert phyplan_envs.__version__ == phyplan_agents.__version__ == __version__
    assert re.fullmatch(r"\d+\.\d+\.\d+", __version__), __version__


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
