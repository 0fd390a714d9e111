"""Actions the env tests build: the reference construction with chosen controls."""
import numpy as np


def reference_action(env, controls=None) -> dict:
    """The reference construction with the given (default: mid-range) controls."""
    description = env.unwrapped.description
    return {"tools": np.array(description.reference_construction),
            "controls": description.layout.midpoint.copy() if controls is None else np.asarray(controls, dtype=float)}
