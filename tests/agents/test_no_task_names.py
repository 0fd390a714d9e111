"""PhyPlan and MCTS Tool+Control read no task name: their code works from the public description alone.

Every identifier and every string constant (docstrings aside: prose may name a task) of
``phyplan_agents/phyplan`` and ``baselines/mcts_tool_control.py`` is checked for the tasks' names.
"""
import ast
import re
from pathlib import Path

import pytest

from phyplan_envs.tasks import TASKS

ROOT = Path(__file__).resolve().parents[2]
CHECKED = sorted((ROOT / "phyplan_agents" / "phyplan").rglob("*.py")) + [ROOT / "baselines" / "mcts_tool_control.py"]
TASK_NAME = re.compile(r"(?<![a-z])(" + "|".join(TASKS) + r")(?![a-z])")


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the docstring nodes of a module, its classes and functions."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                found.add(id(first.value))
    return found


def _names_and_strings(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, text) of every identifier and non-docstring string constant."""
    docstrings, found = _docstrings(tree), []
    for node in ast.walk(tree):
        line = getattr(node, "lineno", 0)
        if isinstance(node, ast.Name):
            found.append((line, node.id))
        elif isinstance(node, ast.Attribute):
            found.append((line, node.attr))
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            found.append((line, node.name))
        elif isinstance(node, ast.arg):
            found.append((line, node.arg))
        elif isinstance(node, ast.keyword) and node.arg:
            found.append((line, node.arg))
        elif isinstance(node, ast.alias):
            found.append((line, node.asname or node.name))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            found.append((line, node.value))
    return found


def test_the_check_sees_a_task_name_in_code_but_not_in_a_docstring():
    tree = ast.parse('"""The Bridge task."""\nproxy = PROXIES["Bridge"]\nclass SlideProxy: pass\nslide_skill = 1\n')
    hits = sorted(text for _, text in _names_and_strings(tree) if TASK_NAME.search(text))
    assert hits == ["Bridge", "SlideProxy"]


@pytest.mark.parametrize("path", CHECKED, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_task_name_in_identifiers_or_strings(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    hits = [f"line {line}: {text!r}" for line, text in _names_and_strings(tree) if TASK_NAME.search(text)]
    assert not hits, f"{path.relative_to(ROOT)} names a task: " + "; ".join(hits)
