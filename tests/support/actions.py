"""Actions the env tests build: the reference construction with chosen controls."""
import numpy as np


def midpoint_controls(task) -> np.ndarray:
    return np.array([0.5 * (c.low + c.high) for c in task.controls])


def reference_action(env, controls=None) -> dict:
    """The reference construction with the given (default: mid-range) controls."""
    task = env.unwrapped.task
    return {"tools": np.array(task.reference_construction),
            "controls": midpoint_controls(task) if controls is None else np.asarray(controls, dtype=float)}
