"""Bit-for-bit tests hold only on the MuJoCo release their numbers were recorded with.

A newer release may move a contact by a fraction of a millimetre, and a trial that grazes an edge
turns that into centimetres; the published numbers are defined on the pinned release
(``phyplan_envs._version.MUJOCO_VERSION``). On any other release these tests skip, in one line
that says why and what holds there (a tolerance twin of the same trials, or the calibration laws).
"""
from __future__ import annotations

import mujoco
import pytest


#: What a bit-for-bit test's skip says runs in its place, when a tolerance twin checks the same trials.
TOLERANCE_TWIN = "the tolerance test of the same trials runs instead"


def recorded_with(version: str, instead: str = TOLERANCE_TWIN) -> pytest.MarkDecorator:
    """Skip a bit-for-bit test unless the installed MuJoCo is ``version``, the one its numbers came from;
    the one-line reason ends with ``instead``: what holds on the installed release."""
    return pytest.mark.skipif(
        mujoco.__version__ != version,
        reason=f"bit for bit only on MuJoCo {version}, which recorded the numbers; {mujoco.__version__} is "
               f"installed, so {instead}")
