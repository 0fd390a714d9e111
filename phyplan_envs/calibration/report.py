"""The calibration's outputs: the fitted table (``phyplan_envs/data/contact_calibration.json``) and
the published report (``docs/calibration.md``)."""
from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Sequence

import mujoco

from phyplan_envs.calibration.checks import RestitutionCheck
from phyplan_envs.calibration.fitting import FrictionStudyRow, StudyRow
from phyplan_envs.calibration.rigs import Slide
from phyplan_envs.calibration.settings import (BALL_MASSES, CONE, CONTACT_PHASES, CREEP_FRICTION,
                                               CREEP_INCLINE_DEGREES, FIT_SPEEDS, FRICTION_DAMPING,
                                               IMPACT_CHOSEN, IMPACT_SPEEDUP, IMPACT_SUBSTEPS, IMPRATIO,
                                               INCLINE_DEGREES, INTEGRATOR, LOW_SPEED, PUCK_HALF_HEIGHT,
                                               PUCK_MASS, PUCK_RADIUS, RESTITUTION_GRID,
                                               RESTITUTION_TOLERANCE, SKIN_SOLIMP, SLIDE_FRICTIONS,
                                               SLIDE_RESTITUTIONS, SLIDE_SPEEDS, SLIDE_TOLERANCE, STIFFNESS,
                                               STUDY_RESTITUTIONS, TIMESTEP)
from phyplan_envs.contacts import CALIBRATION_FILE

REPO = Path(__file__).resolve().parents[2]
JSON_PATH = CALIBRATION_FILE
DOC_PATH = REPO / "docs" / "calibration.md"
COMMAND = "python -m phyplan_envs.calibration"


def calibration_json(dampings: Sequence[float], fit_errors: Sequence[float], impact_dampings: Sequence[float],
                     impact_fit_errors: Sequence[float]) -> str:
    table = {
        "description": "Contact calibration of phyplan_envs.contacts: direct-form solref damping per pair "
                       "restitution (interpolate linearly), fitted for the settings below.",
        "generated_by": COMMAND,
        "mujoco_version": mujoco.__version__,
        "timestep": TIMESTEP,
        "integrator": INTEGRATOR,
        "cone": CONE,
        "impratio": IMPRATIO,
        "stiffness": STIFFNESS,
        "solimp": list(SKIN_SOLIMP),
        "friction_damping": FRICTION_DAMPING,
        "fit": {"speeds": list(FIT_SPEEDS), "contact_phases": len(CONTACT_PHASES),
                "criterion": "minimise max |measured - target| over speeds x phases (plane, 1 kg ball)"},
        "restitution": list(RESTITUTION_GRID),
        "damping": [round(b, 3) for b in dampings],
        "fit_max_error": [round(e, 4) for e in fit_errors],
        "impact": {
            "description": "The impact class (wedge pairs): its own stiffness and skin, stepped 'substeps' "
                           "times finer than 'timestep' while such a contact is close; damping fitted at that "
                           "finer timestep.",
            "stiffness": IMPACT_CHOSEN.stiffness,
            "solimp": list(IMPACT_CHOSEN.solimp),
            "substeps": IMPACT_SUBSTEPS,
            "restitution": list(RESTITUTION_GRID),
            "damping": [round(b, 3) for b in impact_dampings],
            "fit_max_error": [round(e, 4) for e in impact_fit_errors],
        },
    }
    return json.dumps(table, indent=1) + "\n"


def percent_error(ratio: float) -> str:
    return f"{100 * (ratio - 1):+.1f}"


def restitution_table(checks: list[RestitutionCheck]) -> list[str]:
    lines = ["| target e | damping | " + " | ".join(f"{v:g} m/s" for v in (LOW_SPEED,) + FIT_SPEEDS)
             + " | max err | incline err | incline dv_t (m/s) | pen. (mm) |",
             "|" + "---|" * (2 + len(FIT_SPEEDS) + 1 + 4)]
    for c in checks:
        cells = [f"{c.ranges[v][0]:.3f}-{c.ranges[v][1]:.3f}" for v in (LOW_SPEED,) + FIT_SPEEDS]
        lines.append(f"| {c.target:.2f} | {c.damping:.1f} | " + " | ".join(cells)
                     + f" | {c.max_error:.3f} | {c.oblique_max_error:.3f} | {c.oblique_tangential_change:.4f} "
                       f"| {1000 * c.max_penetration:.1f} |")
    return lines


def study_table(rows: list[StudyRow]) -> list[str]:
    header = " | ".join(f"e = {e:g}" for e in STUDY_RESTITUTIONS)
    lines = [f"| setting | {header} | fitted damping ({' / '.join(f'{e:g}' for e in STUDY_RESTITUTIONS)}) "
             "| pen. at 8 m/s (mm) |", "|---|" + "---|" * (len(STUDY_RESTITUTIONS) + 2)]
    for r in rows:
        cells = " | ".join(f"{e:.3f} ({g:.3f})" for e, g in zip(r.errors, r.gravity_errors))
        dampings = " / ".join(f"{b:.0f}" for b in r.dampings)
        lines.append(f"| {r.label} | {cells} | {dampings} | {1000 * r.penetration:.1f} |")
    return lines


@dataclasses.dataclass
class ImpactReport:
    """What the impact class's section shows."""

    checks: list[RestitutionCheck]
    interpolation: tuple[float, float]
    rest: dict[float, float]
    slides: dict[tuple[float, float, float], Slide]
    study: list[StudyRow]
    bounce: str  # benchmarks/bounce_range.py's output


def impact_markdown(report: ImpactReport) -> list[str]:
    worst = max(report.checks, key=lambda c: c.max_error)
    scene_checks = [c for c in report.checks if 0.25 <= c.target <= 0.8]
    half = next(c for c in report.checks if c.target == 0.5)
    slides = list(report.slides.values())
    lines = [
        "",
        "## Impact contacts (wedges)",
        "",
        "Every pair of a wedge (incline and base plate) uses the impact class, `contacts.IMPACT` "
        "(`pair_attributes(..., impact=True)`); the scene steps "
        f"{IMPACT_SUBSTEPS} times finer ({1e6 * IMPACT_CHOSEN.timestep:g} us) while the object is within "
        "reach of such a geom (`phyplan_envs.physics`), and the class is calibrated at that timestep.",
        "",
        "Why: with the standard class a contact lasts about 7 ms. During it the ball keeps its tangential "
        "velocity but not the normal one, so free flight starts where the rigid bounce would have been "
        "(e x normal speed x 7 ms) earlier along the normal: up to 1.7 cm back and 1.9 cm low at the highest "
        "Bounce drop. The flight after a 45-degree bounce descends steeply, so the landing range fell 4-13 % "
        "short of the rigid-impact prediction, growing with the drop height (table below). On top of the lag, "
        "the range after a fast bounce changes by about 2 / (1 - e^2) times the relative error of e, so the "
        "standard class's contact-phase scatter of e (+-0.03) alone moves it by several percent.",
        "",
        f"* Stiffness {IMPACT_CHOSEN.stiffness:.0f} ({IMPACT_SPEEDUP:g}^2 x {STIFFNESS:.0f}) and skin width "
        f"{1000 * IMPACT_CHOSEN.solimp[2]:g} mm (0.3 mm / {IMPACT_SPEEDUP:g}): the standard contact made "
        f"{IMPACT_SPEEDUP:g} times shorter, so the lag is {IMPACT_SPEEDUP:g} times smaller.",
        f"* Timestep / {IMPACT_SUBSTEPS}: {IMPACT_SPEEDUP:g} keeps as many steps per contact as the standard "
        "class has; the further factor 4 quarters the contact-phase error of e (first order in the step).",
        "* Cost: a Bounce trial of 700-1800 scene steps takes 150-300 more MuJoCo steps (the fine steps from "
        "just before the contact to its end, about 2 ms, and while the ball passes low over the base plate); "
        "no other contact is stepped finer.",
        f"* The skin, the friction damping ({FRICTION_DAMPING:g}) and impratio are the standard class's: a "
        "puck's pair with a wedge has friction 0.2 (0.4 and 0), checked below.",
        "",
        "Restitution of the impact class (same protocol, phases spread over its own timestep):",
        "",
        *restitution_table(report.checks),
        "",
        f"* Largest error over 1-8 m/s: {worst.max_error:.3f} (target {worst.target:.2f}); over the scene range "
        f"0.25-0.80: {max(c.max_error for c in scene_checks):.3f}; penetration at 8 m/s "
        f"{1000 * half.max_penetration:.1f} mm at e = 0.5.",
        f"* Between grid points: largest error {report.interpolation[0]:.3f} (e = {report.interpolation[1]:.3f}).",
        f"* Resting penetration: {', '.join(f'{1000 * d:.3f} mm ({m:g} kg ball)' for m, d in report.rest.items())}.",
        f"* Puck slides at pair friction 0.2 (pair restitutions {', '.join(f'{e:g}' for e in SLIDE_RESTITUTIONS)}, "
        f"v = {', '.join(f'{v:g}' for v in SLIDE_SPEEDS)} m/s): largest distance error "
        f"{100 * max(abs(x.distance_ratio - 1) for x in slides):.1f} %, largest tilt "
        f"{math.degrees(max(x.max_tilt for x in slides)):.1f} degrees, largest lift "
        f"{1000 * max(x.max_lift for x in slides):.2f} mm.",
        "",
        "Candidates (worst |e - target| as in the stiffness study below; in brackets the speed-only part):",
        "",
        *study_table(report.study),
        "",
        "The restitution alone does not choose between them: the lag does. While choosing, the env's wedge "
        "pairs re-parametrised with each candidate (31 drop heights, 3 yaws) gave a largest range error of "
        "about 6 % (speed-up 2), 4 % (speed-up 4, 8 substeps) and 3-4 % (the chosen one; table below); the "
        "lag shrinks with the speed-up, and the substeps cut the phase scatter of e, which the range magnifies "
        "(x 2 / (1 - e^2)).",
        "",
        "### Bounce range",
        "",
        "`python benchmarks/bounce_range.py`: the simulated range against the rigid-impact prediction "
        "from the exact first-contact height (see the script's docstring), `standard` = the wedge pairs "
        "with the standard class and no substeps (the contacts before the impact class), `impact` = as "
        "shipped. Tolerance 5 %.",
        "",
        report.bounce.strip(),
    ]
    return lines


def calibration_markdown(checks: list[RestitutionCheck], interpolation: tuple[float, float],
                         friction_oblique: dict[float, tuple[float, float]], rest: dict[float, float],
                         puck_rest: float, slides: dict[tuple[float, float, float], Slide],
                         study: list[StudyRow], timestep_study: list[StudyRow], integrators: tuple[float, float],
                         friction_rows: list[FrictionStudyRow], impact: ImpactReport, runtime: float) -> str:
    worst = max(checks, key=lambda c: c.max_error)
    scene_checks = [c for c in checks if 0.25 <= c.target <= 0.8]
    half = next(c for c in checks if c.target == 0.5)
    normal_low = min(half.ranges[v][0] for v in FIT_SPEEDS)
    normal_high = max(half.ranges[v][1] for v in FIT_SPEEDS)
    phase_half_band = max(0.5 * (c.ranges[v][1] - c.ranges[v][0]) for c in checks for v in FIT_SPEEDS)
    slow_misses = [c.target for c in checks
                   if max(abs(e - c.target) for e in c.ranges[LOW_SPEED]) > RESTITUTION_TOLERANCE]
    oblique_text = " and ".join(f"{low:.3f}-{high:.3f} (pair friction {mu:g})"
                                for mu, (low, high) in friction_oblique.items())
    lines = [
        "# Contact calibration",
        "",
        f"Generated by `{COMMAND}` (MuJoCo {mujoco.__version__}, {runtime:.0f} s). The fitted table is "
        "`phyplan_envs/data/contact_calibration.json`; `phyplan_envs.contacts.pair_attributes` turns it into "
        "the attributes of every `<pair>`.",
        "",
        "## Settings",
        "",
        f"* `PHYSICS_OPTIONS`: timestep {1000 * TIMESTEP:g} ms, integrator `{INTEGRATOR}`, cone `{CONE}`, "
        f"impratio {IMPRATIO:g}.",
        f"* Normal direction: direct-form `solref = (-{STIFFNESS:.0f}, -damping(e))`, damping fitted per "
        f"restitution e on the grid {RESTITUTION_GRID[0]:.2f}..{RESTITUTION_GRID[-1]:.2f} (step 0.05) and "
        "interpolated linearly; a pair restitution outside that range raises `ValueError`.",
        f"* `solimp = {SKIN_SOLIMP}`: the impedance rises from {SKIN_SOLIMP[0]} at the surface to "
        f"{SKIN_SOLIMP[1]} within the first {1000 * SKIN_SOLIMP[2]:g} mm of penetration (a thin soft skin) and "
        "is constant below it, over nearly all of an impact's penetration. A fully constant impedance would "
        "meet the restitution tolerance too (see the stiffness study); the skin is there for sliding contacts "
        "(see Friction) and happens to lower the restitution error as well.",
        f"* Friction: pair friction = mean of the materials', elliptic cone, condim 3 (condim 1 when it is 0), "
        f"`solreffriction = (-{STIFFNESS:.0f}, -{FRICTION_DAMPING:g})` for every friction coefficient.",
        f"* Wedge pairs use a second, stiffer class stepped {IMPACT_SUBSTEPS} times finer while close: see "
        "Impact contacts (wedges) at the end; everything above it is about the standard class.",
        "* No contact margin or gap: in MuJoCo a margin only moves the surface outwards (the constraint "
        "acts on distance - margin), so it cannot change when a contact is first seen relative to the "
        "surface, and a gap only hides contacts from the solver.",
        "",
        "## Method",
        "",
        "Restitution is measured as in a drop test: the ball (sphere r = 0.02 m) starts just above the "
        "surface with the prescribed velocity, and e = (outgoing normal velocity) / (incoming normal "
        "velocity), both taken from the simulation states: the incoming one at the first state in contact, "
        "the outgoing one at the first state without contact after it. How far above the surface the ball "
        "starts decides where, within a timestep, it first touches (the *contact phase*). The phase changes "
        f"the measured e by up to +-{phase_half_band:.3f} at {1000 * TIMESTEP:g} ms, far more than the impact "
        "speed does, and a scene meets every phase, so each measurement below covers "
        f"{len(CONTACT_PHASES)} phases evenly spread over one timestep (start heights 0 .. v dt above the "
        "surface).",
        "",
        "The damping per grid restitution is the one that minimises the largest |measured e - target| over "
        f"the impact speeds {', '.join(f'{v:g}' for v in FIT_SPEEDS)} m/s and all phases (plane, 1 kg ball). "
        "Every measurement decreases with the damping, so that damping is found by bisection on the centre "
        "of the measured range. With the direct form the constraint dynamics are a mass-independent "
        "spring-damper in acceleration units, so the same table holds for both ball masses and every "
        "geometry: the check below repeats the measurement on a plane, a box and a convex mesh for balls "
        f"of {' and '.join(f'{m:g}' for m in BALL_MASSES)} kg, through `pair_attributes`.",
        "",
        "## Restitution",
        "",
        "Measured e (min-max over 3 surfaces x 2 masses x phases) per impact speed. 'max err' is over "
        f"1-8 m/s; 0.5 m/s is shown for information (not fitted). 'incline' is the {INCLINE_DEGREES:g}-degree "
        "frictionless incline hit by a vertical fall: largest error of the normal velocity ratio and largest "
        "change of the tangential velocity beyond the free-flight (gravity) prediction. 'pen.' is the "
        "deepest penetration at 8 m/s.",
        "",
        *restitution_table(checks),
    ]
    lines += [
        "",
        f"* Largest error over 1-8 m/s: {worst.max_error:.3f} (target {worst.target:.2f}); over the scene range "
        f"0.25-0.80: {max(c.max_error for c in scene_checks):.3f}. Tolerance: {RESTITUTION_TOLERANCE}.",
        f"* Between grid points (linear interpolation, plane, 1 kg): largest error {interpolation[0]:.3f} "
        f"(e = {interpolation[1]:.3f}).",
        "* 0.5 m/s lies outside the calibrated 1-8 m/s: gravity acts during a larger part of the contact. "
        f"There the error exceeds the tolerance for e = {', '.join(f'{e:.2f}' for e in slow_misses) or 'none'}"
        " (0.000: the ball does not come off the surface).",
        "* The deep penetration at high speed is the price of a stiffness that keeps the contact long "
        "enough (about 15 timesteps) for the phase error to stay small; see the stiffness study.",
        f"* With friction (condim 3, target 0.5), balls dropped at 45 degrees onto a plane (they start to "
        f"spin) give a normal ratio of {oblique_text} over 1-8 m/s, the same as normal impacts "
        f"({normal_low:.3f}-{normal_high:.3f}).",
        f"* Resting penetration (plane, e = 0.5): {', '.join(f'{1000 * d:.3f} mm ({m:g} kg ball)' for m, d in rest.items())}"
        f"; puck on the table: {1000 * puck_rest:.3f} mm.",
    ]
    lines += [
        "",
        "## Friction",
        "",
        f"A puck (cylinder r = {PUCK_RADIUS}, half height {PUCK_HALF_HEIGHT}, {PUCK_MASS:g} kg) rests on a box "
        "table and is given a horizontal speed v; the table shows distance / (v^2 / (2 mu g)) - 1 in percent "
        f"(g = 9.81), pair restitution 0.5. Tolerance {100 * SLIDE_TOLERANCE:g} %.",
        "",
        "| pair friction | " + " | ".join(f"v = {v:g}" for v in SLIDE_SPEEDS) + " | max tilt (deg) | max lift (mm) |",
        "|" + "---|" * (len(SLIDE_SPEEDS) + 3),
    ]
    for friction in SLIDE_FRICTIONS:
        row = [slides[(0.5, friction, v)] for v in SLIDE_SPEEDS]
        lines.append(f"| {friction:.2f} | " + " | ".join(percent_error(s.distance_ratio) for s in row)
                     + f" | {math.degrees(max(s.max_tilt for s in row)):.1f} | {1000 * max(s.max_lift for s in row):.2f} |")
    all_slides = list(slides.values())
    lines += [
        "",
        f"Over pair restitutions {', '.join(f'{e:g}' for e in SLIDE_RESTITUTIONS)} ({len(all_slides)} slides): "
        f"largest distance error {100 * max(abs(s.distance_ratio - 1) for s in all_slides):.1f} %, largest tilt "
        f"{math.degrees(max(s.max_tilt for s in all_slides)):.1f} degrees (no puck tips over), largest lift "
        f"{1000 * max(s.max_lift for s in all_slides):.2f} mm, largest speed left at the end "
        f"{max(s.final_speed for s in all_slides):.4f} m/s.",
        "",
        "MuJoCo's soft elliptic cone couples the normal and the friction rows: while a contact slides, the "
        "solver raises the normal force by roughly mu x (friction damping) x (sliding speed). With the "
        "friction rows sharing the normal damping (MuJoCo's default; 70-900 here, depending on the "
        "restitution) a puck launched at 4 m/s hops off the table by millimetres and rocks; the distance stays "
        "close on average but single slides are off by a few percent (first row of the comparison below). "
        "Three choices keep the hop small while Coulomb's law holds:",
        "",
        f"* a separate, smaller friction damping (`solreffriction`, {FRICTION_DAMPING:g}), the same for every "
        "friction coefficient (so a scene may change `pair_friction` at run time); below a sliding speed of "
        "about mu g / damping the friction is viscous, which adds about mu g / (2 damping^2) to the distance "
        "(under 1 % at 0.5 m/s);",
        "* the soft skin of `solimp`: near the surface the normal impedance is small, which makes the "
        "solver's normal rows much softer than its friction rows there, so the extra normal force the cone "
        "asks for is largely absorbed instead of lifting the puck;",
        f"* impratio {IMPRATIO:g}: the friction rows use the impedance at the surface ({SKIN_SOLIMP[0]}), which "
        "alone would make static friction creep; impratio hardens them again (creep on an incline below).",
        "",
        f"Friction settings compared (all {len(all_slides)} slides each; creep = mean speed of a puck left on a "
        f"{CREEP_INCLINE_DEGREES:g}-degree incline with pair friction {CREEP_FRICTION}, inside the cone):",
        "",
        "| setting | max err | mean err | max tilt (deg) | max lift (mm) | creep (mm/s) |",
        "|---|---|---|---|---|---|",
    ]
    for r in friction_rows:
        lines.append(f"| {r.label} | {100 * r.max_error:.1f} % | {100 * r.mean_error:.2f} % | "
                     f"{math.degrees(r.max_tilt):.1f} | {1000 * r.max_lift:.2f} | {1000 * r.creep_speed:.3f} |")
    lines += [
        "",
        "## Stiffness, impedance and timestep",
        "",
        "Worst |measured e - target| over 1-8 m/s and all contact phases (plane, 1 kg), each setting with its "
        "own fitted damping; in brackets the part that the impact speed alone explains (half the spread of "
        "the per-speed means over the phases; mostly gravity, which acts during the contact). Penetration is "
        "the deepest at 8 m/s.",
        "",
        *study_table(study + timestep_study),
    ]
    lines += [
        "",
        "Reading the table:",
        "",
        "* The error is dominated by the contact phase, a discretisation error: the contact starts and ends "
        "between two steps, but the spring-damper acts over whole steps. It grows with sqrt(stiffness) x "
        "timestep (the fraction of the contact that one step represents) and with the damping (low e). "
        "The speed-only part (gravity during the contact) shrinks with the stiffness instead (constant "
        "impedance rows).",
        "* The soft skin lowers the error further, presumably because the spring-damper is weak in the first "
        "fraction of a millimetre, so the partial first and last steps of the contact weigh less.",
        "* Timestep convergence: with the stiffness fixed, halving the timestep roughly halves the phase "
        "error (first order, as expected of the semi-implicit Euler step), and the fitted damping changes "
        "little, so the calibration approximates a well-defined continuous contact. 0.5 ms already meets the "
        "+-0.05 tolerance with a margin, so the scenes keep 0.5 ms; 0.25 ms would halve the error at twice "
        "the cost.",
        "* Integrator: Euler and implicitfast give the same contacts (largest difference in e "
        f"{integrators[0]:.1e} at e = 0.5): MuJoCo applies constraint forces explicitly in both, and "
        "implicitfast only treats joint damping implicitly, which helps the scenes' hinges. MuJoCo's new "
        f"`discrete` integrator, implicit in the constraints, damps the contact numerically: without any "
        f"damping it reaches only e = {integrators[1]:.3f}, so it cannot be calibrated over the grid.",
        f"* Stiffness {STIFFNESS:.0f}: lower stiffness lowers the error slightly but lets an 8 m/s ball sink "
        f"deeper (already {1000 * half.max_penetration:.0f} mm at e = 0.5 and "
        f"{1000 * checks[-1].max_penetration:.0f} mm at e = {checks[-1].target:g}, for a 20 mm radius); higher "
        "stiffness costs accuracy at this timestep (the impact class pays for its stiffness with substeps).",
    ]
    lines += impact_markdown(impact)
    return "\n".join(lines) + "\n"


