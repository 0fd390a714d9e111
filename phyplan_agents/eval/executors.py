"""The ``concurrent.futures.Executor`` a sweep runs its units on: in-process, a process pool, or Ray."""
from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor

from phyplan_agents.eval.provenance import is_installed

EXECUTORS = ("process", "ray")


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the platform has one, e.g. under
    ``taskset`` or a container's CPU set), else every core: the default of ``--workers``."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


class InProcessExecutor(Executor):
    """Runs each submitted call at once in this process (``--workers 1``): no pool to start, and a
    debugger or a test's monkeypatch sees the whole unit. Agents still run in their own process."""

    def submit(self, fn: Callable, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as error:
            future.set_exception(error)
        return future


class RayExecutor(Executor):
    """Submits each call as a Ray task; connects to the cluster named by ``RAY_ADDRESS``, or starts a
    private local Ray instance when it is unset. Every node needs the package installed and the
    results folder on a shared filesystem.

    :param num_cpus: CPUs of a local Ray instance (ignored when connecting to a cluster).
    :param ray_init_kwargs: more keyword arguments for ``ray.init`` (e.g. ``runtime_env``).
    """

    def __init__(self, num_cpus: int | None = None, **ray_init_kwargs):
        import ray

        if ray.is_initialized():
            where = "the Ray instance this process already started"
        else:
            address = os.environ.get("RAY_ADDRESS")
            if address is None:
                # "local" starts a fresh instance. With no address ray.init would join the last cluster
                # started on this machine, whose record in Ray's temp folder outlives it: a stale one fails.
                address = "local"
                if num_cpus is not None:
                    ray_init_kwargs["num_cpus"] = num_cpus
            ray.init(address=address, **ray_init_kwargs)
            where = "a private local Ray instance" if address == "local" else f"the Ray cluster at {address}"
        #: Which Ray the sweep runs on, for the CLIs to say.
        self.where = f"{where} ({ray.cluster_resources().get('CPU', 0):g} CPUs)"
        self._ray = ray
        self._remote_functions: dict[Callable, object] = {}

    def submit(self, fn: Callable, /, *args, **kwargs) -> Future:
        if fn not in self._remote_functions:
            self._remote_functions[fn] = self._ray.remote(fn)
        return self._remote_functions[fn].remote(*args, **kwargs).future()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Leave the Ray instance running: the caller (or ``ray.shutdown()``) owns it."""


def make_executor(kind: str = "process", workers: int = 1) -> Executor:
    """The executor behind ``--executor`` and ``--workers``: one worker runs units in this process;
    more, a pool of that many processes, each unit's agent single-threaded in its own process
    (:mod:`phyplan_agents.eval.agent_process`), so that ``workers`` units fill ``workers`` cores."""
    if kind not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if kind == "ray":
        if not is_installed("ray"):
            raise ValueError("--executor ray needs Ray, which is not installed: pip install 'phyplan[ray]'")
        return RayExecutor(num_cpus=workers)
    if workers == 1:
        return InProcessExecutor()
    # spawn: the pool's workers must not inherit this process's threads (tqdm, torch).
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
