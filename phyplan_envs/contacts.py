"""Calibrated contact parameters shared by every scene.

Every explicit ``<pair>`` of a PhyPlan scene takes its attributes from :func:`pair_attributes`.
A material has a friction coefficient and a coefficient of restitution; a pair uses the mean of
its two materials' values (our averaging rule).

* **Restitution.** The normal direction is MuJoCo's direct-form spring-damper,
  ``solref = (-stiffness, -damping)``: a stiffness per contact class and a damping fitted per
  target restitution by ``python -m phyplan_envs.calibration``. The fitted tables live in
  ``data/contact_calibration.json`` (read at import into :data:`CALIBRATION`; the module-level
  names are its values) and are interpolated linearly between their grid points. Pair restitutions
  outside the calibrated range raise ``ValueError``.
* **Contact classes.** :data:`STANDARD` serves every pair but the impact pairs: a soft contact
  (about 7 ms) that keeps resting and sliding contacts accurate at the scene timestep.
  :data:`IMPACT` serves the pairs a ball bounces off at speed (the wedges): a soft contact shifts
  where free flight starts by the distance the rigid bounce would have flown meanwhile, which a
  45-degree wedge turns into a range error growing with the impact speed. The impact class is
  :data:`IMPACT_SPEEDUP` times faster (stiffness x its square, the skin / its value), and the scene
  steps :attr:`ContactClass.substeps` times finer while such a contact is close
  (``phyplan_envs.physics``), so its damping is fitted at that finer timestep.
* **Friction.** Elliptic cone, ``condim`` 3 (1 for a frictionless pair). The friction rows get
  their own damping, ``solreffriction = (-stiffness, -FRICTION_DAMPING)``, chosen so that
  sliding follows Coulomb's law without lifting the slider off the surface. It does not depend
  on the friction coefficient, so changing ``mjModel.pair_friction`` at run time keeps it valid.
* **Impedance.** ``solimp`` is a thin soft skin: the impedance is small at the surface and reaches
  its final, constant value within a fraction of a millimetre of penetration. The skin keeps a
  sliding contact from lifting off (MuJoCo's soft elliptic cone raises the normal force while a
  contact slides); below it the restitution is set by ``solref`` alone, independently of the
  masses and the geometry.

The calibration holds for :data:`PHYSICS_OPTIONS` only (timestep, integrator, cone, impratio):
scenes must apply all of them. ``docs/calibration.md`` reports the measured accuracy.
"""
from __future__ import annotations

import bisect
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

CALIBRATION_FILE = Path(__file__).resolve().parent / "data" / "contact_calibration.json"

TORSIONAL_FRICTION = 0.005  # MuJoCo's defaults; unused with condim 3, kept for completeness
ROLLING_FRICTION = 0.0001


def _check_table(path: Path, section: str, table: dict[str, Any]) -> None:
    restitution = [float(e) for e in table["restitution"]]
    damping = [float(b) for b in table["damping"]]
    if len(restitution) < 2 or len(restitution) != len(damping):
        raise ValueError(f"{path} ({section}): restitution and damping must be equally long lists of at least 2 values")
    if any(later <= earlier for earlier, later in zip(restitution, restitution[1:])):
        raise ValueError(f"{path} ({section}): the restitution grid must increase strictly")
    if any(not math.isfinite(b) or b < 0 for b in damping):
        raise ValueError(f"{path} ({section}): every damping must be finite and non-negative")


def _load_calibration(path: Path) -> dict[str, Any]:
    """Read and sanity-check the fitted tables written by ``python -m phyplan_envs.calibration``."""
    try:
        table = json.loads(path.read_text())
    except FileNotFoundError:
        # The calibration cannot rewrite it from nothing: it runs inside phyplan_envs, which loads it.
        raise FileNotFoundError(f"{path} is missing: reinstall phyplan or restore the file from the "
                                "repository") from None
    _check_table(path, "standard", table)
    _check_table(path, "impact", table["impact"])
    if int(table["impact"]["substeps"]) < 1:
        raise ValueError(f"{path} (impact): substeps must be a positive integer")
    return table


def _finite(name: str, value: float) -> float:
    """``value`` as a float; ``ValueError`` naming it if it is not a finite real number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a number") from None
    if not math.isfinite(number):
        raise ValueError(f"{name}={value!r} is not a finite number")
    return number


def pair_friction(friction_a: float, friction_b: float) -> float:
    """The pair's friction coefficient: the mean of two non-negative material frictions."""
    values = [_finite(name, value) for name, value in (("friction_a", friction_a), ("friction_b", friction_b))]
    for name, value in zip(("friction_a", "friction_b"), values):
        if value < 0:
            raise ValueError(f"{name}={value!r} is negative: friction coefficients are >= 0")
    return 0.5 * (values[0] + values[1])


def pair_restitution(restitution_a: float, restitution_b: float) -> float:
    """The pair's coefficient of restitution: the mean of two material restitutions in [0, 1]."""
    values = [_finite(name, value)
              for name, value in (("restitution_a", restitution_a), ("restitution_b", restitution_b))]
    for name, value in zip(("restitution_a", "restitution_b"), values):
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"{name}={value!r} is outside [0, 1]")
    return 0.5 * (values[0] + values[1])


@dataclasses.dataclass(frozen=True)
class ContactClass:
    """One calibrated family of pairs: a stiffness, an impedance and a damping per restitution.

    ``substeps`` is how many MuJoCo steps replace one scene step (of ``scene_timestep``) while a
    contact of the class is close: the class is calibrated at ``scene_timestep / substeps``.
    """

    name: str
    stiffness: float
    solimp: tuple[float, float, float, float, float]
    substeps: int
    restitution_grid: tuple[float, ...]
    damping_grid: tuple[float, ...]
    scene_timestep: float

    @classmethod
    def from_table(cls, name: str, table: dict[str, Any], scene_timestep: float) -> "ContactClass":
        return cls(name, float(table["stiffness"]), tuple(float(x) for x in table["solimp"]),
                   int(table.get("substeps", 1)), tuple(float(e) for e in table["restitution"]),
                   tuple(float(b) for b in table["damping"]), scene_timestep)

    @property
    def timestep(self) -> float:
        """The timestep the class is calibrated for."""
        return self.scene_timestep / self.substeps

    @property
    def restitution_range(self) -> tuple[float, float]:
        return self.restitution_grid[0], self.restitution_grid[-1]

    def damping_for_restitution(self, restitution: float) -> float:
        """Direct-form normal damping that gives ``restitution``, interpolated in the fitted table.

        Raises ``ValueError`` if ``restitution`` lies outside :attr:`restitution_range`.
        """
        e = _finite("restitution", restitution)
        low, high = self.restitution_range
        if not low <= e <= high:
            raise ValueError(f"restitution {e!r} is outside the calibrated range [{low}, {high}]")
        grid, dampings = self.restitution_grid, self.damping_grid
        upper = min(bisect.bisect_right(grid, e), len(grid) - 1)
        e0, e1 = grid[upper - 1], grid[upper]
        b0, b1 = dampings[upper - 1], dampings[upper]
        return b0 + (b1 - b0) * (e - e0) / (e1 - e0)

    def solref_for_restitution(self, restitution: float) -> tuple[float, float]:
        """The ``solref`` (direct form, ``(-stiffness, -damping)``) of a pair with ``restitution``."""
        return (-self.stiffness, -self.damping_for_restitution(restitution))


@dataclasses.dataclass(frozen=True)
class Calibration:
    """The contact settings of one calibration file: the physics options and the two contact classes.

    :data:`CALIBRATION` is the file shipped with the package, read at import. The calibration reads
    the file it has just rewritten with :meth:`from_file` (the imported module predates it) and
    checks it through :meth:`pair_attributes`, the code every scene uses.
    """

    physics_options: dict[str, Any]
    friction_damping: float
    standard: ContactClass
    impact: ContactClass

    @classmethod
    def from_file(cls, path: Path) -> "Calibration":
        """The settings of the calibration file at ``path``, sanity-checked."""
        table = _load_calibration(path)
        timestep = float(table["timestep"])
        physics_options = {
            "timestep": timestep,
            "cone": table["cone"],
            "integrator": table["integrator"],
            "impratio": float(table["impratio"]),
        }
        return cls(physics_options, float(table["friction_damping"]),
                   ContactClass.from_table("standard", table, timestep),
                   ContactClass.from_table("impact", table["impact"], timestep))

    def pair_attributes(self, friction_a: float, restitution_a: float,
                        friction_b: float, restitution_b: float, impact: bool = False) -> dict[str, Any]:
        """Attributes of the MuJoCo ``<pair>`` between materials a and b.

        The result is meant for ``root.contact.add("pair", geom1=..., geom2=..., **attrs)``. The pair
        friction and restitution are the means of the two materials' values; ``impact`` picks the
        :attr:`impact` class instead of :attr:`standard` (the scene must then step that pair's
        contacts with :attr:`ContactClass.substeps`). Raises ``ValueError`` (naming the offending
        value) for a non-finite input, a negative friction, a material restitution outside [0, 1] or
        a pair restitution outside the class's calibrated range.
        """
        contact_class = self.impact if impact else self.standard
        friction = pair_friction(friction_a, friction_b)
        restitution = pair_restitution(restitution_a, restitution_b)
        try:
            solref = contact_class.solref_for_restitution(restitution)
        except ValueError as error:
            raise ValueError(f"pair restitution {restitution!r} (mean of restitution_a={restitution_a!r} and "
                             f"restitution_b={restitution_b!r}): {error}") from None
        attrs: dict[str, Any] = {
            "condim": 3 if friction > 0 else 1,
            "friction": (friction, friction, TORSIONAL_FRICTION, ROLLING_FRICTION, ROLLING_FRICTION),
            "solref": solref,
            "solimp": contact_class.solimp,
        }
        if friction > 0:
            attrs["solreffriction"] = (-contact_class.stiffness, -self.friction_damping)
        return attrs


CALIBRATION = Calibration.from_file(CALIBRATION_FILE)

TIMESTEP: float = CALIBRATION.physics_options["timestep"]
FRICTION_DAMPING: float = CALIBRATION.friction_damping
PHYSICS_OPTIONS: dict[str, Any] = CALIBRATION.physics_options
STANDARD = CALIBRATION.standard
IMPACT = CALIBRATION.impact
IMPACT_SPEEDUP: float = math.sqrt(IMPACT.stiffness / STANDARD.stiffness)

# The standard class under the names every scene and test has used so far.
CONTACT_STIFFNESS: float = STANDARD.stiffness
SOLIMP: tuple[float, float, float, float, float] = STANDARD.solimp
RESTITUTION_GRID: tuple[float, ...] = STANDARD.restitution_grid
DAMPING_GRID: tuple[float, ...] = STANDARD.damping_grid
RESTITUTION_RANGE: tuple[float, float] = STANDARD.restitution_range
damping_for_restitution = STANDARD.damping_for_restitution
solref_for_restitution = STANDARD.solref_for_restitution
# Every scene's <pair> takes its attributes from the shipped calibration.
pair_attributes = CALIBRATION.pair_attributes
