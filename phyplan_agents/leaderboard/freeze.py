"""The freeze record: what every agent was when its configuration was frozen, and the test seed drawn after.

The protocol (``docs/leaderboard.md``, "Dev and test") tunes on the dev split, freezes every agent,
draws a test seed no one has seen and only then runs the test split. This module makes those steps
commands that check what they claim::

    python -m phyplan_agents.leaderboard.freeze record          # at a clean commit: every agent's hash
    git add leaderboard_results/freeze.json && git commit -m "Freeze"
    python -m phyplan_agents.leaderboard.freeze check           # do the agents still build as frozen?
    python -m phyplan_agents.leaderboard.freeze add-tasks       # after held-out tasks land (agents untouched)
    git add leaderboard_results/freeze.json && git commit -m "Held-out tasks after the freeze"
    python -m phyplan_agents.leaderboard.freeze draw-test-seed  # once: refuses unless nothing ran has changed
    git add leaderboard_results/freeze.json && git commit -m "Test seed"

``record`` writes, for every registered agent of this project, its entry point, the fit budget of
the paper preset, the digest of the weights it loads and its configuration hash (the one its result
files will record), with the commit and the registered tasks, into ``leaderboard_results/freeze.json``.
``add-tasks`` admits tasks registered after the freeze (the held-out tasks, which no agent may have
met while it was tuned): it refuses unless no file of the agents' code (:data:`AGENT_CODE`) changed
since the freeze and every agent still builds with its recorded hash, then records the new tasks and
the commit from which the code that runs is fixed. ``draw-test-seed`` refuses unless the tree is
clean, the record is committed, no file of the code that runs (:data:`RUNNING_CODE`) changed since
that commit (the freeze's, or the last ``add-tasks``') and every agent still builds with its
recorded hash; it then draws the seed with :func:`secrets.randbelow` and records it with the commit
and the time. The paper preset takes its test seed from there
(:func:`~phyplan_agents.leaderboard.presets.frozen_test_seed`).
"""
from __future__ import annotations

import argparse
import datetime
import json
import secrets
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from phyplan_agents.eval import configuration, provenance
from phyplan_agents.eval.agent_process import load_entry_point
from phyplan_agents.eval.cli import fit_budget_of
from phyplan_agents.eval.registry import AgentSpec, is_own_agent, registered_agents
from phyplan_agents.leaderboard.presets import FREEZE_FILE, PRESETS
from phyplan_envs.files import atomic_path
from phyplan_envs import TASKS

#: The files whose change changes what a run does: no file under them may change between the freeze
#: and the test seed's draw (documentation, benchmarks and tests may).
RUNNING_CODE = ("phyplan_envs", "phyplan_agents", "baselines", "setup.cfg", "pyproject.toml")
#: The agents' code, what decides their actions: ``add-tasks`` refuses when a file under these changed
#: since the freeze (tasks may land after it, and the harness and the leaderboard may learn to run
#: them; the agents may not change). The test seed's draw then holds all of :data:`RUNNING_CODE`.
AGENT_CODE = ("phyplan_agents/phyplan", "phyplan_agents/common", "baselines")
#: The seed's range: that of ``--test-seed`` (a non-negative 31-bit integer).
SEED_RANGE = 2 ** 31


class FreezeError(RuntimeError):
    """A freeze step refused: the tree, the record or an agent is not what the step needs."""


def own_agents() -> list[AgentSpec]:
    """This project's registered agents (third-party ones installed beside it are not frozen here)."""
    return [spec for spec in registered_agents() if is_own_agent(spec.entry_point)]


def agent_record(spec: AgentSpec, fit_budget: int) -> dict[str, Any]:
    """What the result files of ``spec`` at ``fit_budget`` will record of its configuration (built here)."""
    try:
        agent = load_entry_point(spec.entry_point)()
        weights = configuration.weights_record(agent.weights())
    except Exception as error:  # an agent that cannot be built here (a missing extra): recorded as such
        return {"entry_point": str(spec.entry_point), "fit_budget": fit_budget, "hash": None,
                "error": f"{type(error).__name__}: {error}"[:300]}
    built = configuration.configuration_record(configuration.spec_record(spec), str(spec.entry_point),
                                               configuration.agent_config(agent), fit_budget, weights)
    return {"entry_point": str(spec.entry_point), "fit_budget": fit_budget, "hash": built["hash"],
            "weights": None if weights is None else weights["digest"]}


def _git(source: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=source, capture_output=True, text=True, timeout=60,
                          check=True).stdout


def _clean_commit(source: Path) -> str:
    commit = provenance.git_commit.__wrapped__(source)  # the tree now, not when this process first asked
    if commit is None:
        raise FreezeError(f"{source} is not a git checkout: a freeze records a commit")
    if commit.endswith("+dirty"):
        changed = _git(source, "status", "--porcelain", "--untracked-files=normal").splitlines()
        raise FreezeError(f"the tree has changes ({len(changed)} file(s), e.g. {changed[0].strip()!r}): commit or "
                          "remove them first, so the record names the code that runs")
    return commit


def _read(path: Path) -> dict[str, Any]:
    if not path.exists():
        raise FreezeError(f"no freeze record at {path}: run 'python -m phyplan_agents.leaderboard.freeze record' "
                          "at the commit whose agents are final")
    try:
        return json.loads(path.read_text())
    except ValueError as error:
        raise FreezeError(f"{path} is not a freeze record ({error}); restore it from git") from None


def _write(path: Path, record: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as temporary:
        temporary.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")


def record_freeze(path: Path, source: Path, agents: Sequence[AgentSpec], trainer_budget: int,
                  tasks: Sequence[str] = tuple(TASKS)) -> dict[str, Any]:
    """Write the freeze record of ``agents`` (and the registered ``tasks``) at the clean commit of
    ``source`` to ``path``."""
    commit = _clean_commit(source)
    record = {"commit": commit, "recorded_at": _now(), "trainer_fit_budget": trainer_budget,
              "running_code": list(RUNNING_CODE), "test_seed": None, "tasks": list(tasks), "added_tasks": [],
              "agents": {spec.name: agent_record(spec, fit_budget_of(spec, trainer_budget)) for spec in agents}}
    _write(path, record)
    return record


def _code_commit(record: dict[str, Any]) -> str:
    """The commit since which the code that runs may not change: the last ``add-tasks``', else the freeze's."""
    return record["added_tasks"][-1]["commit"] if record.get("added_tasks") else record["commit"]


def _committed_record(path: Path, source: Path) -> dict[str, Any]:
    """The record at ``path``, refused unless it is committed and no test seed was drawn from it yet."""
    record = _read(path)
    if record.get("test_seed") is not None:
        drawn = record["test_seed"]
        raise FreezeError(f"a test seed was already drawn for this freeze ({drawn['seed']}, at {drawn['drawn_at']}); "
                          "a new draw needs a new freeze record")
    relative = path.resolve().relative_to(source.resolve()).as_posix()
    if not _git(source, "ls-files", relative).strip():
        raise FreezeError(f"{relative} is not committed: commit the freeze record first")
    return record


def _changed(source: Path, since: str, head: str, paths: Sequence[str]) -> list[str]:
    return _git(source, "diff", "--name-only", since, head, "--", *paths).split()


def add_tasks(path: Path, source: Path, agents: Sequence[AgentSpec], tasks: Sequence[str] = tuple(TASKS)) -> list[str]:
    """Admit the ``tasks`` registered since the freeze into the committed record at ``path``; returns
    their names. Refuses (:class:`FreezeError`) when there are none, when the agents' code changed since
    the freeze or when an agent no longer builds as frozen."""
    head = _clean_commit(source)
    record = _committed_record(path, source)
    known = set(record.get("tasks", ())) | {name for added in record.get("added_tasks", ()) for name in added["tasks"]}
    new = [name for name in tasks if name not in known]
    if not new:
        raise FreezeError(f"no task was registered since the freeze (the record knows {sorted(known)})")
    changed = _changed(source, record["commit"], head, AGENT_CODE)
    if changed:
        raise FreezeError(f"{len(changed)} file(s) of the agents' code changed since the freeze at "
                          f"{record['commit'][:12]} (e.g. {changed[0]}): the agents have seen the new tasks' "
                          "time; record a new freeze")
    different = mismatches(record, agents)
    if different:
        raise FreezeError("agents do not build as frozen: " + "; ".join(different))
    record.setdefault("added_tasks", []).append({"tasks": new, "commit": head, "added_at": _now()})
    _write(path, record)
    return new


def mismatches(record: dict[str, Any], agents: Sequence[AgentSpec]) -> list[str]:
    """One line per agent that does not build as the record froze it (or that the record does not know)."""
    frozen = record["agents"]
    lines = [f"{spec.name}: registered after the freeze" for spec in agents if spec.name not in frozen]
    for spec in agents:
        if spec.name in frozen:
            now = agent_record(spec, frozen[spec.name]["fit_budget"])
            if now["hash"] != frozen[spec.name]["hash"]:
                lines.append(f"{spec.name}: configuration hash {now['hash']} (weights {now.get('weights')}), frozen "
                             f"as {frozen[spec.name]['hash']} (weights {frozen[spec.name].get('weights')})"
                             + (f"; {now['error']}" if now.get("error") else ""))
    names = {spec.name for spec in agents}
    lines += [f"{name}: frozen, but no longer registered" for name in frozen if name not in names]
    return lines


def draw_test_seed(path: Path, source: Path, agents: Sequence[AgentSpec]) -> int:
    """Draw the test seed into the committed freeze record at ``path``; refuses (:class:`FreezeError`)
    unless nothing that runs changed since the freeze and every agent builds as frozen."""
    head = _clean_commit(source)
    record = _committed_record(path, source)
    since = _code_commit(record)
    changed = _changed(source, since, head, record["running_code"])
    if changed:
        what = "the freeze" if since == record["commit"] else "the tasks were added"
        raise FreezeError(f"{len(changed)} file(s) of the code that runs changed since {what} at "
                          f"{since[:12]} (e.g. {changed[0]}): record a new freeze")
    different = mismatches(record, agents)
    if different:
        raise FreezeError("agents do not build as frozen: " + "; ".join(different))
    seed = secrets.randbelow(SEED_RANGE)
    record["test_seed"] = {"seed": seed, "drawn_at": _now(), "commit": head}
    _write(path, record)
    return seed


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m phyplan_agents.leaderboard.freeze", description=__doc__.split(
        "\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("step", choices=("record", "check", "add-tasks", "draw-test-seed"))
    parser.add_argument("--file", type=Path, default=FREEZE_FILE, help=f"the freeze record (default: {FREEZE_FILE})")
    args = parser.parse_args(argv)
    source = Path.cwd()
    agents = own_agents()
    try:
        if args.step == "record":
            record = record_freeze(args.file, source, agents, PRESETS["paper"].fit_budget)
            failed = [name for name, entry in record["agents"].items() if entry["hash"] is None]
            print(f"froze {len(record['agents'])} agents at {record['commit'][:12]} into {args.file}"
                  + (f"; could not build {', '.join(failed)} here" if failed else "")
                  + f"; commit it: git add {args.file} && git commit")
        elif args.step == "check":
            different = mismatches(_read(args.file), agents)
            for line in different:
                print(line, file=sys.stderr)
            if different:
                return 1
            print(f"every agent builds as frozen in {args.file}")
        elif args.step == "add-tasks":
            added = add_tasks(args.file, source, agents)
            print(f"added the task(s) {', '.join(added)} to {args.file} (the agents build as frozen); commit it: "
                  f"git add {args.file} && git commit")
        else:
            seed = draw_test_seed(args.file, source, agents)
            print(f"test seed {seed} drawn into {args.file}; commit it: git add {args.file} && git commit")
    except FreezeError as error:
        print(f"{parser.prog} {args.step}: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
