"""Process-wide settings for programs that run agents: one explicit call, never an import side effect.

:func:`setup_runtime` is called by the harness's agent process before it builds the agent, and by
this project's programs that train or run torch models themselves (``phyplan-eval``,
``phyplan-leaderboard``, the PINN trainer, the examples). Library code never calls it.
"""
from __future__ import annotations

import importlib.util
import os
import sys


def setup_runtime(torch_threads: int | None = None) -> None:
    """Prepare this process for torch-based agents; call it at a program's start.

    * Keeps torch from importing triton on a machine without a GPU. ``torch.optim`` imports
      triton when it is installed, and importing triton after Mesa's EGL was initialised
      (``MUJOCO_GL=egl``, or the first headless frame) crashes the process: both bundle LLVM.
      Triton needs a GPU, so without one it is of no use. Must run before ``torch.optim`` is imported.
    * ``torch_threads``: torch's intra-op threads (the harness runs one agent per core: 1). If
      torch is not imported yet this sets ``OMP_NUM_THREADS``, which torch reads when it is, so an
      agent that never uses torch does not pay torch's import (2 s) for it.

    :param torch_threads: threads for ``torch.set_num_threads``; ``None`` leaves torch's default.
    """
    if torch_threads is not None and torch_threads < 1:
        raise ValueError(f"torch_threads must be a positive integer, got {torch_threads!r}")
    if "triton" not in sys.modules and importlib.util.find_spec("triton") is not None:
        import torch  # only where triton is installed: its GPU check needs torch

        if not torch.cuda.is_available():
            sys.modules["triton"] = None  # "import triton" now raises ImportError, which torch handles
    if torch_threads is None:
        return
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(torch_threads)
    else:
        os.environ["OMP_NUM_THREADS"] = str(torch_threads)
