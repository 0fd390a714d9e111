"""The chosen contact settings (written to the JSON, read back by ``phyplan_envs.contacts``), the
test protocol of the rigs, and the candidate settings the design studies compare."""
from __future__ import annotations

import dataclasses
from typing import Any

# --- the chosen settings (written to the JSON, read back by phyplan_envs.contacts) -------------
TIMESTEP = 0.0005
INTEGRATOR = "implicitfast"
CONE = "elliptic"
IMPRATIO = 100.0
STIFFNESS = 2.0e5
SKIN_SOLIMP = (0.02, 0.99, 0.0003, 0.5, 2.0)  # soft 0.3 mm skin, then constant impedance 0.99
FRICTION_DAMPING = 100.0
RESTITUTION_GRID = tuple(round(0.10 + 0.05 * i, 2) for i in range(19))  # 0.10 .. 1.00
# The impact class (wedges): the standard contact made IMPACT_SPEEDUP times shorter (stiffness x its
# square, skin width / it) and stepped IMPACT_SUBSTEPS times finer while it is close: the speed-up
# shortens the free-flight lag, the extra factor 4 quarters the contact-phase error of e.
IMPACT_SPEEDUP = 4.0
IMPACT_SUBSTEPS = 16

# --- the test protocol --------------------------------------------------------------------------
BALL_RADIUS = 0.02
BALL_MASSES = (1.0, 0.0335)
SURFACES = ("plane", "box", "mesh")
FIT_SPEEDS = (1.0, 2.0, 4.0, 6.0, 8.0)
LOW_SPEED = 0.5  # reported, not fitted: gravity acts during the whole contact
CONTACT_PHASES = tuple((i + 0.5) / 16 for i in range(16))
RESTITUTION_TOLERANCE = 0.05
INCLINE_DEGREES = 45.0
MAX_IMPACT_STEPS = 4000  # a ball still touching after 2 s has stopped: restitution 0
BISECTION_STEPS = 22

PUCK_RADIUS, PUCK_HALF_HEIGHT, PUCK_MASS = 0.02, 0.01, 1.0
TABLE_HALF_LENGTH = 10.0
SLIDE_FRICTIONS = tuple(round(0.10 + 0.05 * i, 2) for i in range(10))  # 0.10 .. 0.55
SLIDE_SPEEDS = (0.5, 1.0, 2.0, 3.0, 4.0)
SLIDE_RESTITUTIONS = (0.3, 0.5, 0.75)
SLIDE_TOLERANCE = 0.05
SETTLE_TIME = 0.3
CREEP_INCLINE_DEGREES, CREEP_FRICTION = 10.0, 0.3

MUJOCO_DEFAULT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
CONSTANT_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)
STUDY_RESTITUTIONS = (0.25, 0.5, 0.8)
STUDY_STIFFNESSES = (1.0e5, 2.0e5, 4.0e5)
STUDY_TIMESTEPS = (0.001, 0.0005, 0.00025)


# --- contact settings ----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ContactSetting:
    """The options and pair parameters of a candidate calibration, except the fitted damping."""

    timestep: float = TIMESTEP
    integrator: str = INTEGRATOR
    impratio: float = IMPRATIO
    stiffness: float = STIFFNESS
    solimp: tuple[float, ...] = SKIN_SOLIMP
    friction_damping: float | None = FRICTION_DAMPING  # None: friction rows reuse solref (MuJoCo default)

    def options(self) -> dict[str, Any]:
        return {"timestep": self.timestep, "cone": CONE, "integrator": self.integrator, "impratio": self.impratio}

    def pair(self, damping: float, friction: float = 0.0) -> dict[str, Any]:
        """``<pair>`` attributes with normal ``damping`` and pair ``friction``."""
        attrs: dict[str, Any] = {"condim": 3 if friction > 0 else 1,
                                 "friction": (friction, friction, 0.005, 0.0001, 0.0001),
                                 "solref": (-self.stiffness, -damping), "solimp": self.solimp}
        if friction > 0 and self.friction_damping is not None:
            attrs["solreffriction"] = (-self.stiffness, -self.friction_damping)
        return attrs


CHOSEN = ContactSetting()


def impact_setting(speedup: float = IMPACT_SPEEDUP, substeps: int = IMPACT_SUBSTEPS) -> ContactSetting:
    """The standard setting ``speedup`` times faster, at the timestep / ``substeps``."""
    solimp = SKIN_SOLIMP[:2] + (SKIN_SOLIMP[2] / speedup,) + SKIN_SOLIMP[3:]
    return dataclasses.replace(CHOSEN, timestep=TIMESTEP / substeps, stiffness=STIFFNESS * speedup ** 2,
                               solimp=solimp)


IMPACT_CHOSEN = impact_setting()
