"""The package version and the MuJoCo release its numbers are defined on, each in one place.

setup.cfg reads ``__version__``; both packages re-export it. ``MUJOCO_VERSION`` is the release that
setup.cfg pins (``tests/test_packaging.py`` checks they agree): the contact calibration was fitted
on it and the committed results were recorded with it, so a fresh install reproduces them bit for
bit. Other releases keep the calibration laws within their tolerances, not the last bits
(``docs/tasks.md``, "MuJoCo versions").
"""

__version__ = "0.1.0"
MUJOCO_VERSION = "4.1.0"
