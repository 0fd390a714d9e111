"""The package layers, one row each: phyplan_envs < phyplan_agents.eval and phyplan_agents.runtime <
phyplan_agents.common < phyplan_agents.phyplan < baselines.

Each layer imports only its own and the layers below it; the baselines import PhyPlan only where
declared (:data:`BASELINES_ON_PHYPLAN`); the agents and the evaluation framework see the envs only
through their public modules; and no two modules import each other. Every import counts: at load
time, inside a function (lazy) or for type hints only (``if TYPE_CHECKING:``), since each is a
coupling of the design whether or not it runs at load time.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("phyplan_envs", "phyplan_agents", "baselines")
#: Each layer's rank, by module prefix (the longest prefix that matches decides); ``phyplan_agents``
#: itself and its ``__main__`` are the framework's front, re-exporting ``phyplan_agents.eval``.
LAYERS = {
    "phyplan_envs": 0,
    "phyplan_agents": 1,
    "phyplan_agents.eval": 1,
    "phyplan_agents.runtime": 1,
    "phyplan_agents.leaderboard": 2,
    "phyplan_agents.common": 2,
    "phyplan_agents.phyplan": 3,
    "baselines": 4,
}
#: The one declared exception among the baselines: MCTS Tool+Control is PhyPlan with an outer MCTS
#: instead of its GFlowNet, so it builds on PhyPlan's agent, proxy and searches.
BASELINES_ON_PHYPLAN = {"baselines.mcts_tool_control"}
#: What an agent or the harness may import of the envs: the agents' API (the description declares
#: the setting's tolerances), the wrappers, files, versions, the split ids and how entry points are read. Not the realistic
#: setting's generator (``realism``) nor the camera pipeline (``perception``): what an agent may
#: know of them is in ``TaskDescription.tolerances``.
PUBLIC_ENV_MODULES = {"phyplan_envs", "phyplan_envs.description", "phyplan_envs.wrappers", "phyplan_envs.files",
                      "phyplan_envs._version", "phyplan_envs.seeding", "phyplan_envs.plugins"}
#: The one declared exception: the PINN data lab builds MuJoCo skill scenes from env parts.
ENV_INTERNALS_ALLOWED = "phyplan_agents.phyplan.pinn.lab"


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(path): path for package in PACKAGES for path in (ROOT / package).rglob("*.py")}


def within(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def imported_modules(name: str) -> set[str]:
    """The project modules ``name`` imports anywhere: at load time, in functions, under ``TYPE_CHECKING``."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            found.add(source)
            found.update(f"{source}.{alias.name}" for alias in node.names if f"{source}.{alias.name}" in MODULES)
    return {module for module in found if module.split(".")[0] in PACKAGES}


def layer(name: str) -> int:
    return LAYERS[max((prefix for prefix in LAYERS if within(name, prefix)), key=len)]


def test_every_module_has_a_layer():
    assert all(name.split(".")[0] in LAYERS for name in MODULES)
    assert layer("phyplan_agents.common.gp") == 2 and layer("phyplan_agents.__main__") == 1


@pytest.mark.parametrize("name", sorted(MODULES))
def test_module_imports_only_lower_layers_and_public_env_modules(name):
    for imported in imported_modules(name):
        assert layer(imported) <= layer(name), f"{name} imports {imported}, a layer above it"
        if within(name, "baselines") and within(imported, "phyplan_agents.phyplan"):
            assert name in BASELINES_ON_PHYPLAN, f"the baseline {name} imports PhyPlan's {imported}"
        if not within(name, "phyplan_envs") and within(imported, "phyplan_envs") \
                and not within(name, ENV_INTERNALS_ALLOWED):
            assert imported in PUBLIC_ENV_MODULES, f"{name} imports the env internal {imported}"


def import_circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm), each sorted."""
    index: dict[str, int] = {}
    lowest: dict[str, int] = {}
    stack: list[str] = []
    circles = []

    def visit(name: str) -> None:
        index[name] = lowest[name] = len(index)
        stack.append(name)
        for imported in sorted(graph[name]):
            if imported not in index:
                visit(imported)
                lowest[name] = min(lowest[name], lowest[imported])
            elif imported in stack:
                lowest[name] = min(lowest[name], index[imported])
        if lowest[name] == index[name]:
            component = []
            while not component or component[-1] != name:
                component.append(stack.pop())
            if len(component) > 1:
                circles.append(sorted(component))

    for name in sorted(graph):
        if name not in index:
            visit(name)
    return circles


def test_no_import_cycles():
    # A package imports its own submodules to re-export them; a submodule importing its package is
    # not a circle of design, so that edge is left out.
    graph = {name: {imported for imported in imported_modules(name) & set(MODULES)
                    if imported != name and not name.startswith(imported + ".")} for name in MODULES}
    circles = import_circles(graph)
    assert not circles, "import circles: " + "; ".join(" <-> ".join(circle) for circle in circles)


def test_the_harness_and_the_agents_do_not_reach_into_the_env():
    for package in ("phyplan_agents", "baselines"):
        for path in (ROOT / package).rglob("*.py"):
            text = path.read_text(encoding="utf-8")
            assert "unwrapped.task" not in text, f"{path.relative_to(ROOT)} reads env.unwrapped.task"
            assert "PhyPlanEnv.step" not in text, f"{path.relative_to(ROOT)} patches PhyPlanEnv.step"
