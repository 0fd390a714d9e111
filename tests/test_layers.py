"""The package layers: phyplan_envs <- phyplan_agents.eval <- (phyplan_agents.phyplan, baselines).

Each layer imports only the layers below it, the agents and the evaluation framework see the envs
only through their public modules, and no two modules import each other at load time.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("phyplan_envs", "phyplan_agents", "baselines")
#: What an agent or the harness may import of the envs: the agents' API and the env's arguments.
PUBLIC_ENV_MODULES = {"phyplan_envs", "phyplan_envs.description", "phyplan_envs.wrappers", "phyplan_envs.files",
                      "phyplan_envs.realism", "phyplan_envs.perception", "phyplan_envs._version"}
#: The one declared exception: the PINN data lab builds MuJoCo skill scenes from env parts.
ENV_INTERNALS_ALLOWED = "phyplan_agents.phyplan.pinn.lab"


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(path): path for package in PACKAGES for path in (ROOT / package).rglob("*.py")}


def is_type_checking_block(node: ast.stmt) -> bool:
    """``if TYPE_CHECKING:``: imports for type hints only, never run."""
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def imported_modules(name: str, top_level_only: bool) -> set[str]:
    """The project modules ``name`` imports (``top_level_only``: at load time, not inside functions)."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    if top_level_only:  # imports under `with`, `if` or `try` at module level run at load time too
        nodes = [n for top in tree.body if not isinstance(top, (ast.FunctionDef, ast.ClassDef))
                 and not is_type_checking_block(top) for n in ast.walk(top)]
    else:
        nodes = list(ast.walk(tree))
    found = set()
    for node in nodes:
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
    if name.startswith("phyplan_envs"):
        return 0
    if name.startswith("phyplan_agents.eval") or name in ("phyplan_agents.runtime",):
        return 1
    return 2  # PhyPlan, the baselines, and the package fronts that gather them


@pytest.mark.parametrize("name", sorted(MODULES))
def test_module_imports_only_lower_layers_and_public_env_modules(name):
    for imported in imported_modules(name, top_level_only=False):
        if name == "phyplan_agents" or name.startswith("phyplan_agents.__"):
            continue  # the package front re-exports the framework; it imports no agent
        assert layer(imported) <= layer(name), f"{name} imports {imported}, a layer above it"
        if not name.startswith("phyplan_envs") and imported.startswith("phyplan_envs") \
                and not name.startswith(ENV_INTERNALS_ALLOWED):
            assert imported in PUBLIC_ENV_MODULES, f"{name} imports the env internal {imported}"
        if name.startswith("phyplan_agents.phyplan"):
            assert not imported.startswith("baselines"), f"{name} (PhyPlan) imports the baseline {imported}"


def test_no_import_cycles_at_load_time():
    graph = {name: imported_modules(name, top_level_only=True) & set(MODULES) for name in MODULES}
    state: dict[str, str] = {}
    stack: list[str] = []

    def visit(name: str) -> None:
        state[name] = "open"
        stack.append(name)
        for imported in sorted(graph[name]):
            # A package imports its own submodules to re-export them; only a submodule importing a
            # module that imports it back is a circle.
            if imported == name or name.startswith(imported + "."):
                continue
            if state.get(imported) == "open":
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(imported):] + [imported]))
            if imported not in state:
                visit(imported)
        stack.pop()
        state[name] = "done"

    for name in sorted(graph):
        if name not in state:
            visit(name)


def test_the_harness_and_the_agents_do_not_reach_into_the_env():
    for package in ("phyplan_agents", "baselines"):
        for path in (ROOT / package).rglob("*.py"):
            text = path.read_text(encoding="utf-8")
            assert "unwrapped.task" not in text, f"{path.relative_to(ROOT)} reads env.unwrapped.task"
            assert "PhyPlanEnv.step" not in text, f"{path.relative_to(ROOT)} patches PhyPlanEnv.step"
