"""The task registry: ``phyplan.tasks`` entry points, ours and other packages', and its one-line errors."""
import dataclasses
import importlib.metadata
import json
import shutil
import sys
import warnings
import zlib
from pathlib import Path

import gymnasium as gym
import pytest

import phyplan_envs
from phyplan_agents.eval.cli import TASK_ORDER, parse_tasks
from phyplan_envs import catalog
from phyplan_envs import tasks as registry
from phyplan_envs.analysis import reference
from phyplan_envs.seeding import SPLIT_IDS, benchmark_context_sequence, env_context_root

EXAMPLE = Path(__file__).resolve().parents[1] / "support" / "third_party_task"
OURS = {"Launch": "launch", "Slide": "slide", "Bounce": "bounce", "Bridge": "bridge", "Ricochet": "ricochet",
        "Cascade": "cascade", "Causeway": "causeway", "Spillway": "spillway"}
#: Two task names with one CRC-32, the spawn key of the env's realistic-setting streams.
SAME_CRC = ("TfejCBZYB", "TeNLZdt")


def test_our_tasks_are_entry_points_and_registered_ids():
    entry_points = {ep.name: ep.value for ep in importlib.metadata.entry_points(group=registry.ENTRY_POINT_GROUP)}
    assert entry_points == {name: f"phyplan_envs.tasks.{module}:{name}" for name, module in OURS.items()}
    assert set(phyplan_envs.TASKS) == set(OURS) and not phyplan_envs.BROKEN_TASKS
    for name, env_id in phyplan_envs.ENV_ID_OF.items():
        assert gym.spec(env_id).kwargs == {"task": name}
        assert gym.make(env_id).unwrapped.description.reference_construction == \
            phyplan_envs.TASKS[name].reference_construction  # declared: no search
    assert phyplan_envs.tasks.Bridge is phyplan_envs.TASKS["Bridge"]  # help(phyplan_envs.tasks.Bridge)
    assert "{tool_table}" not in phyplan_envs.tasks.Bridge.__doc__  # its page is rendered


@pytest.fixture
def site(tmp_path, monkeypatch):
    """A folder on sys.path where a test installs packages (a module and a .dist-info with entry points)."""
    monkeypatch.syspath_prepend(str(tmp_path))
    before = set(sys.modules)
    yield tmp_path
    for name in set(sys.modules) - before:  # the plugin modules the test imported
        if name.startswith("phyplan_") and not name.startswith(("phyplan_envs", "phyplan_agents")):
            del sys.modules[name]


def install(site: Path, distribution: str, entry_points: dict[str, str], modules: dict[str, str] = {}) -> None:
    info = site / f"{distribution.replace('-', '_')}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {distribution}\nVersion: 0.1\n")
    lines = "".join(f"{name} = {value}\n" for name, value in entry_points.items())
    (info / "entry_points.txt").write_text(f"[{registry.ENTRY_POINT_GROUP}]\n{lines}")
    for module, source in modules.items():
        (site / f"{module}.py").write_text(source)


def install_example(site: Path) -> None:
    shutil.copy(EXAMPLE / "phyplan_ledge.py", site)
    install(site, "phyplan-ledge", {"Ledge": "phyplan_ledge:Ledge"})


def test_a_task_of_another_package_is_registered_after_ours(site):
    install_example(site)
    tasks, broken = registry.read_registry()
    assert list(tasks) == sorted(OURS) + ["Ledge"] and not broken
    assert tasks["Ledge"].reference_construction is None  # it leaves it to the oracle search
    assert "{tool_table}" not in tasks["Ledge"].__doc__


BROKEN_CASES = {
    "missing module": ({"Broken": "phyplan_no_such_module:Broken"}, {},
                       "'Broken = phyplan_no_such_module:Broken' of package phyplan-broken 0.1 cannot be loaded: "
                       "ModuleNotFoundError"),
    "not a task": ({"Broken": "phyplan_broken:Broken"}, {"phyplan_broken": "Broken = 3\n"},
                   "is not a phyplan_envs.task.Task subclass: 3"),
    "another name": ({"Broken": "phyplan_broken:Ledge"},
                     {"phyplan_broken": "from phyplan_envs.tasks.launch import Launch as Ledge\n"},
                     "names a task whose name is 'Launch'"),
    "raises on import": ({"Broken": "phyplan_broken:Broken"}, {"phyplan_broken": "raise RuntimeError('no luck\\nat all')\n"},
                         "cannot be loaded: RuntimeError: no luck at all"),
}


@pytest.mark.parametrize("case", BROKEN_CASES)
def test_a_broken_entry_point_is_left_out_with_one_line_naming_it(site, case, monkeypatch):
    entry_points, modules, expected = BROKEN_CASES[case]
    install(site, "phyplan-broken", entry_points, modules)
    install_example(site)
    with pytest.warns(UserWarning) as caught:
        tasks, broken = registry.read_registry()
    assert "Ledge" in tasks and "Broken" not in tasks  # the others load
    [message] = [str(warning.message) for warning in caught]
    assert message == broken["Broken"] and expected in message and "phyplan-broken 0.1" in message
    assert "\n" not in message
    # Asking for it says why, in the CLIs too.
    monkeypatch.setattr(registry, "BROKEN_TASKS", broken)
    monkeypatch.setattr(phyplan_envs, "BROKEN_TASKS", broken)
    with pytest.raises(ValueError) as error:
        registry.get_task("Broken")
    assert str(error.value) == message
    with pytest.raises(ValueError) as error:
        parse_tasks(["broken"])
    assert str(error.value) == message


@pytest.mark.parametrize("name", ["Ledge", "launch"])
def test_two_packages_registering_one_name_is_an_error_naming_both(site, name):
    install_example(site)
    install(site, "phyplan-other", {name: "phyplan_other:Other"})
    with pytest.raises(ValueError) as error:
        registry.read_registry()
    message = str(error.value)
    assert message.startswith("two packages register a task named ") and "\n" not in message
    if name == "launch":  # names are one in any case: both spellings are named
        assert "'Launch'" in message.partition(":")[0] and "(one name to the registry)" in message
    assert f"'{name} = phyplan_other:Other' of package phyplan-other 0.1" in message
    assert ("of package phyplan-ledge 0.1" if name == "Ledge" else "of package phyplan ") in message


def test_names_keying_one_realistic_stream_are_refused(site):
    assert zlib.crc32(SAME_CRC[0].encode()) == zlib.crc32(SAME_CRC[1].encode())
    install(site, "phyplan-one", {SAME_CRC[0]: "phyplan_one:One"})
    install(site, "phyplan-two", {SAME_CRC[1]: "phyplan_two:Two"})
    with pytest.raises(ValueError, match="would draw the same realistic-setting streams") as error:
        registry.read_registry()
    assert "phyplan-one 0.1" in str(error.value) and "phyplan-two 0.1" in str(error.value)


def test_a_new_task_has_streams_of_its_own_and_ours_are_unchanged():
    """A task's streams derive from its name alone: a new name is new streams, and ours do not move
    (their values are pinned in tests/envs/test_seeding.py and by the committed results)."""
    names = [*OURS, "Ledge", "Launch2", "launch"]
    for split in SPLIT_IDS:
        states = {tuple(benchmark_context_sequence(2026, name, split, index).generate_state(4))
                  for name in names for index in range(3)}
        assert len(states) == 3 * len(names)
    roots = {tuple(env_context_root(0, name).generate_state(4)) for name in names}
    assert len(roots) == len(names)


def test_all_is_the_papers_order_then_the_others(monkeypatch):
    monkeypatch.setattr(phyplan_envs, "TASKS", {**phyplan_envs.TASKS, "Ledge": object})
    monkeypatch.setattr(phyplan_envs, "TASK_NAMES", (*phyplan_envs.TASK_NAMES, "Ledge"))
    assert parse_tasks(["all"]) == [*TASK_ORDER, "Ledge"]


def test_an_unknown_task_names_the_registered_ones():
    with pytest.raises(ValueError, match=r"unknown task 'Nope'; tasks are \['Bounce', 'Bridge', 'Cascade', 'Causeway', 'Launch'"):
        registry.get_task("Nope")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="unknown task 'Nope'"):
            phyplan_envs.PhyPlanEnv("Nope")


def test_the_searched_reference_is_cached_per_revision_of_the_task(site, monkeypatch, tmp_path):
    install_example(site)
    from phyplan_ledge import TABLE_TOP, Ledge

    class LongerTable(Ledge):  # a revision of the task: its scene changed
        def build_fixtures(self, scene) -> None:
            scene.add_box("table", (-0.1, -0.3, TABLE_TOP / 2), (0.2, 0.45, TABLE_TOP / 2), catalog.PUCK)

    searched = []

    def search(task, settings, progress):  # the search's result, without its minute of trials
        searched.append(type(task).__name__)
        return {"task": task.name, "reference": (11,), "final": {(11,): 0.9}, "screen": {(11,): 0.9, (0,): 0.0},
                "seconds": 0.0, "settings": dataclasses.asdict(settings)}

    monkeypatch.setattr(reference, "search_reference", search)
    monkeypatch.setenv("PHYPLAN_CACHE_DIR", str(tmp_path))
    assert reference.searched_reference(Ledge(), progress=None) == (11,)
    assert reference.searched_reference(Ledge(), progress=None) == (11,)
    assert searched == ["Ledge"]  # the second came from the cache
    cached = json.loads(reference.cache_path(Ledge()).read_text())
    assert cached["reference"] == [11] and cached["settings"] == dataclasses.asdict(reference.ON_DEMAND_SETTINGS)
    reference.searched_reference(LongerTable(), progress=None)
    reference.cache_path(Ledge()).write_text("{not json")
    reference.searched_reference(Ledge(), progress=None)
    assert searched == ["Ledge", "LongerTable", "Ledge"]  # a revised task, an unreadable file: searched again


def test_search_settings_name_a_bad_value():
    with pytest.raises(ValueError, match="pool must be an integer >= 1, got 0"):
        reference.SearchSettings(pool=0)
    with pytest.raises(ValueError, match="striker_pendulums_only must be True or False, got 1"):
        reference.SearchSettings(striker_pendulums_only=1)
