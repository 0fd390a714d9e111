"""Process-wide torch settings that must be in place before ``torch.optim`` is first imported."""
from __future__ import annotations

import sys

import torch


def hide_triton_without_gpu() -> None:
    """Keep torch from importing triton on a machine without a GPU.

    ``torch.optim`` imports triton when it is installed. On this project's CPU machines, importing
    triton after dm_control has initialised Mesa's EGL (``import phyplan_envs`` does, headless)
    crashes the process: both bundle LLVM. Triton needs a GPU, so without one it is of no use.
    """
    if not torch.cuda.is_available():
        sys.modules.setdefault("triton", None)
