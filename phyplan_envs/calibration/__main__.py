"""Fit and verify the contact calibration used by every PhyPlan scene.

    python -m phyplan_envs.calibration

Writes ``phyplan_envs/data/contact_calibration.json`` (the settings and the damping-per-restitution
table that ``phyplan_envs.contacts`` loads at import) and ``docs/calibration.md`` (the published
accuracy). Both files are written atomically. Steps:

1. Fit, for every restitution of the grid, the direct-form damping whose measured restitution is
   centred on the target: a bisection on the damping that minimises the largest error over the
   fit impact speeds (1-8 m/s) and over the contact phases (where, within one timestep, the ball
   first touches the surface).
2. Read the written JSON back with ``phyplan_envs.contacts.Calibration.from_file`` (the imported
   module predates it) and check, through its ``pair_attributes``, normal impacts on a plane, a box
   and a convex mesh for both ball masses, an oblique impact on a 45-degree incline, the resting
   penetration and the slide distance of a puck for the scenes' friction coefficients.
3. Design studies that justify the settings: stiffness and impedance, timestep convergence,
   and the friction-row settings.
4. The same fit and checks for the impact class (the wedges' stiffer, finer-stepped contacts) and
   the Bounce range it gives (``benchmarks/bounce_range.py``, run in a fresh process so that it
   imports the tables just written).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import subprocess
import sys
import time

from phyplan_envs.calibration.checks import (check_restitution, class_options, interpolation_error,
                                             oblique_with_friction, resting_penetration)
from phyplan_envs.calibration.fitting import (fit_grid, friction_study, integrator_study, log,
                                              restitution_study)
from phyplan_envs.calibration.report import (DOC_PATH, JSON_PATH, REPO, ImpactReport, calibration_json,
                                             calibration_markdown, percent_error)
from phyplan_envs.calibration.rigs import SlideRig, slide_grid
from phyplan_envs.calibration.settings import (BALL_MASSES, CHOSEN, CONSTANT_SOLIMP, FRICTION_DAMPING,
                                               IMPACT_CHOSEN, IMPACT_SPEEDUP, IMPACT_SUBSTEPS, IMPRATIO,
                                               MUJOCO_DEFAULT_SOLIMP, PUCK_HALF_HEIGHT, RESTITUTION_GRID,
                                               RESTITUTION_TOLERANCE, SKIN_SOLIMP, SLIDE_FRICTIONS,
                                               SLIDE_SPEEDS, SLIDE_TOLERANCE, STIFFNESS, STUDY_STIFFNESSES,
                                               STUDY_TIMESTEPS, TIMESTEP, impact_setting)
from phyplan_envs.contacts import Calibration
from phyplan_envs.files import atomic_write


def check_impact_class(calibration: Calibration) -> ImpactReport:
    """The impact class's checks and study, and the Bounce range (a fresh process: new tables)."""
    log("impact class: checking restitution through pair_attributes(..., impact=True)")
    checks = []
    for target in RESTITUTION_GRID:
        checks.append(check_restitution(calibration, target, impact=True))
        c = checks[-1]
        log(f"  e = {target:.2f}: max error {c.max_error:.3f}, incline {c.oblique_max_error:.3f}, "
            f"penetration at 8 m/s {1000 * c.max_penetration:.1f} mm")
    interpolation = interpolation_error(calibration, impact=True)
    rest = {m: resting_penetration(calibration, m, impact=True) for m in BALL_MASSES}
    slides = slide_grid(lambda mu, e: calibration.pair_attributes(mu, e, mu, e, True),
                        class_options(calibration, True),
                        frictions=(0.2,))
    log(f"  between grid points {interpolation[0]:.3f}; slides at mu 0.2: largest error "
        f"{100 * max(abs(x.distance_ratio - 1) for x in slides.values()):.1f} %")
    study = []
    for speedup, substeps in ((2.0, 8), (IMPACT_SPEEDUP, 8), (IMPACT_SPEEDUP, IMPACT_SUBSTEPS)):
        setting = impact_setting(speedup, substeps)
        study.append(restitution_study(setting, f"skin / {speedup:g}, k = {setting.stiffness:.0f}, "
                                                f"{1e6 * setting.timestep:g} us"))
        log(f"  {study[-1].label}: " + " ".join(f"{e:.3f}" for e in study[-1].errors))
    log("impact class: Bounce range (benchmarks/bounce_range.py)")
    bounce = subprocess.run([sys.executable, str(REPO / "benchmarks" / "bounce_range.py")], check=True,
                            capture_output=True, text=True).stdout
    log(bounce)
    return ImpactReport(checks, interpolation, rest, slides, study, bounce)


def main() -> None:
    argparse.ArgumentParser(prog="python -m phyplan_envs.calibration",
                            description=__doc__.split("\n\n")[0]).parse_args()
    started = time.time()

    dampings, fit_errors = fit_grid(CHOSEN)
    impact_dampings, impact_fit_errors = fit_grid(IMPACT_CHOSEN)
    atomic_write(JSON_PATH, calibration_json(dampings, fit_errors, impact_dampings, impact_fit_errors))
    log(f"wrote {JSON_PATH.relative_to(REPO)}")

    calibration = Calibration.from_file(JSON_PATH)  # the table just written
    log("checking restitution through pair_attributes (plane, box, mesh; both masses; incline)")
    checks = []
    for target in RESTITUTION_GRID:
        checks.append(check_restitution(calibration, target))
        c = checks[-1]
        log(f"  e = {target:.2f}: max error {c.max_error:.3f}, incline {c.oblique_max_error:.3f} "
            f"(dv_t {c.oblique_tangential_change:.4f} m/s), penetration at 8 m/s {1000 * c.max_penetration:.1f} mm")
    interpolation = interpolation_error(calibration)
    log(f"  between grid points: max error {interpolation[0]:.3f} at e = {interpolation[1]:.3f}")
    friction_oblique = {mu: oblique_with_friction(calibration, mu) for mu in (0.25, 0.45)}
    rest = {m: resting_penetration(calibration, m) for m in BALL_MASSES}
    log("  resting penetration: " + ", ".join(f"{1000 * d:.3f} mm ({m:g} kg)" for m, d in rest.items()))

    log("checking friction through pair_attributes (puck slides)")
    slides = slide_grid(lambda mu, e: calibration.pair_attributes(mu, e, mu, e), calibration.physics_options)
    for friction in SLIDE_FRICTIONS:
        row = [slides[(0.5, friction, v)] for v in SLIDE_SPEEDS]
        log(f"  mu = {friction:.2f}: distance error " + " ".join(percent_error(s.distance_ratio) + "%" for s in row))
    puck = SlideRig(calibration.physics_options, calibration.pair_attributes(0.4, 0.5, 0.4, 0.5))
    puck.settle()
    puck_rest = PUCK_HALF_HEIGHT - float(puck.data.qpos[2])

    log("design study: stiffness and impedance")
    study = []
    for solimp, name in ((CONSTANT_SOLIMP, "constant solimp 0.99"), (SKIN_SOLIMP, "soft skin")):
        for stiffness in STUDY_STIFFNESSES:
            setting = dataclasses.replace(CHOSEN, stiffness=stiffness, solimp=solimp)
            study.append(restitution_study(setting, f"{name}, k = {stiffness:.0f}, 0.5 ms"))
            log(f"  {study[-1].label}: " + " ".join(f"{e:.3f}" for e in study[-1].errors))
    log("design study: timestep")
    timestep_study = []
    for timestep in STUDY_TIMESTEPS:
        if timestep == TIMESTEP:
            continue
        setting = dataclasses.replace(CHOSEN, timestep=timestep)
        timestep_study.append(restitution_study(setting, f"soft skin, k = {STIFFNESS:.0f}, {1000 * timestep:g} ms"))
        log(f"  {timestep_study[-1].label}: " + " ".join(f"{e:.3f}" for e in timestep_study[-1].errors))
    integrators = integrator_study(dampings[RESTITUTION_GRID.index(0.5)])
    log(f"design study: integrators: Euler vs implicitfast differ by {integrators[0]:.1e}; "
        f"discrete reaches e = {integrators[1]:.3f} without damping")
    log("design study: friction settings")
    friction_rows = []
    for label, setting in (
            ("MuJoCo default solimp, impratio 1, friction rows use solref",
             dataclasses.replace(CHOSEN, solimp=MUJOCO_DEFAULT_SOLIMP, impratio=1.0, friction_damping=None)),
            (f"MuJoCo default solimp, impratio {IMPRATIO:g}, friction damping {FRICTION_DAMPING:g}",
             dataclasses.replace(CHOSEN, solimp=MUJOCO_DEFAULT_SOLIMP)),
            (f"soft skin, impratio 1, friction damping {FRICTION_DAMPING:g}", dataclasses.replace(CHOSEN, impratio=1.0)),
            (f"soft skin, impratio {IMPRATIO:g}, friction damping {FRICTION_DAMPING:g} (chosen)", CHOSEN)):
        friction_rows.append(friction_study(setting, label))
        r = friction_rows[-1]
        log(f"  {label}: max {100 * r.max_error:.1f} %, tilt {math.degrees(r.max_tilt):.1f} deg, "
            f"lift {1000 * r.max_lift:.2f} mm, creep {1000 * r.creep_speed:.3f} mm/s")

    impact = check_impact_class(calibration)
    runtime = time.time() - started
    atomic_write(DOC_PATH, calibration_markdown(checks, interpolation, friction_oblique, rest, puck_rest, slides,
                                                study, timestep_study, integrators, friction_rows, impact, runtime))
    log(f"wrote {DOC_PATH.relative_to(REPO)} ({runtime:.0f} s)")
    failures = [c.target for c in checks + impact.checks if c.max_error > RESTITUTION_TOLERANCE]
    failures += [k for k, s in (slides | impact.slides).items() if abs(s.distance_ratio - 1) > SLIDE_TOLERANCE]
    if failures:
        log(f"OUT OF TOLERANCE: {failures}")
        sys.exit(1)


if __name__ == "__main__":
    main()
