"""Where can a Ricochet ball land? The study behind Ricochet's goal region.

    python benchmarks/ricochet_reachability.py [--samples 2000000] [--pool 2000]
        [--constructions 9,6 12,6] [--ball-restitution E]

Prints, over a grid of goals g = (-d sin a, -d cos a) covering the whole x >= 0 half-plane
(a in (-pi, 0)), the best reward R = 1 - ||p - g|| / ||g|| that a landing point p can give:

1. **One rebound, idealised** (an upper bound for paths with one wedge contact): a point ball
   leaves the pillar top horizontally at any speed up to the fastest strike of the catalog (the
   10 kg, e = 0.9 pendulum at the largest release angle, single-impact law), along any swing plane,
   meets a frictionless 45-degree incline of the most elastic wedge at any height and facing, and
   flies to the floor. Nothing limits where the wedge stands, the pillar blocks nothing and the
   flight starts at the pillar's centre rather than at its edge (which only shortens the way
   back), so every real one-contact path is, to within the ball's size, in this set.
2. **The real simulator**: the landing points of ``--pool`` candidates of the oracle's pool
   (half uniform, half with the wedge anchored on the ball's path) for each construction; these
   include paths with several contacts (incline, back wall, plate, pillar).

The ball can only come back from the third quadrant, where the pendulum sends it, by reversing
its horizontal motion on the incline. With the other tasks' ball (``--ball-restitution 0.5 --pool
0``: Ricochet-v0) a 45-degree incline turns most of the reversed motion upward and one rebound
reaches no goal with y > 0 at d >= 0.4 with R >= 0.9; with Ricochet's elastic ball (restitution
1.0, the default: the task's own) the bound is R = 1.00 on the whole half-plane, and the simulated
pool of pendulum_12 + wedge_6 comes within 0.1 of every goal (``docs/tasks.md`` section 5.3).
"""
import argparse
import dataclasses
import math
import time

import numpy as np

import phyplan_envs
from phyplan_envs import catalog
from phyplan_envs.analysis.oracle import FAR_GOAL, ControlSearch, nearest_reward
from phyplan_envs.tools import PENDULUM_LENGTH, WEDGE_INCLINE_HALF_SPAN, WEDGE_PLATE_THICKNESS

GRAVITY = 9.81
ANGLES_DEG = tuple(range(-175, 0, 10))
DISTANCES = (0.3, 0.4, 0.5, 0.6)
BALL_START = phyplan_envs.TASKS["Ricochet"].object.start
RICOCHET_BALL = phyplan_envs.TASKS["Ricochet"].object.material


def fastest_strike(ball: catalog.Material, ball_mass: float) -> float:
    """Largest ball speed a catalog pendulum gives (single-impact law, released from horizontal)."""
    bob_speed = math.sqrt(2 * GRAVITY * PENDULUM_LENGTH)
    return max((1 + 0.5 * (v.material.restitution + ball.restitution)) * v.bob_mass / (v.bob_mass + ball_mass)
               * bob_speed for v in catalog.TOOL_CATALOG if v.kind is catalog.ToolKind.PENDULUM)


def one_rebound_landings(samples: int, ball: catalog.Material, rng: np.random.Generator) -> np.ndarray:
    """Landing xy (n, 2) of idealised one-incline-rebound paths of a ``ball`` (see the module docstring)."""
    task = phyplan_envs.TASKS["Ricochet"]()
    radius, start_height = task.object.radius, task.object.start[2]
    wedge_restitution = max(v.material.restitution for v in catalog.TOOL_CATALOG if v.kind is catalog.ToolKind.WEDGE)
    restitution = 0.5 * (wedge_restitution + ball.restitution)
    speed = rng.uniform(0.0, fastest_strike(ball, task.object.mass), samples)
    incline_top = WEDGE_PLATE_THICKNESS + 2 * WEDGE_INCLINE_HALF_SPAN
    height = rng.uniform(WEDGE_PLATE_THICKNESS + radius, incline_top, samples)  # of the ball centre at impact
    plane = rng.uniform(-math.pi / 2, 0.0, samples)
    facing_offset = rng.uniform(-math.pi, math.pi, samples)  # of the incline's facing from the reversed path
    direction = np.stack([np.sin(plane), -np.cos(plane)], axis=1)
    fall_speed = np.sqrt(2 * GRAVITY * (start_height - height))
    impact = direction * (speed * fall_speed / GRAVITY)[:, None]
    cos, sin = np.cos(facing_offset), np.sin(facing_offset)
    facing = np.stack([-direction[:, 0] * cos + direction[:, 1] * sin,
                       -direction[:, 0] * sin - direction[:, 1] * cos], axis=1)
    velocity = np.concatenate([direction * speed[:, None], -fall_speed[:, None]], axis=1)
    normal = np.concatenate([facing, np.ones((samples, 1))], axis=1) / math.sqrt(2)
    approach = np.einsum("ij,ij->i", velocity, normal)
    hits = approach < 0  # the ball moves into the incline
    velocity = velocity - (1 + restitution) * approach[:, None] * normal
    up = velocity[:, 2]
    flight = (up + np.sqrt(up ** 2 + 2 * GRAVITY * (height - radius))) / GRAVITY
    return (impact + velocity[:, :2] * flight[:, None])[hits]


def simulated_landings(construction: tuple[int, ...], pool: int, seed: int) -> np.ndarray:
    env = phyplan_envs.PhyPlanEnv(phyplan_envs.TASKS["Ricochet"]())
    outcomes = ControlSearch(env, construction, pool_size=pool, seed=seed).simulated_outcomes
    return outcomes[np.linalg.norm(outcomes - np.asarray(FAR_GOAL), axis=1) > 1.0]


def print_best_reward_grid(title: str, landings: np.ndarray) -> None:
    print(f"\n{title} ({len(landings)} landing points): best R per goal")
    print("  a (deg) | " + " ".join(f"d={d:.1f}" for d in DISTANCES))
    for degrees in ANGLES_DEG:
        a = math.radians(degrees)
        row = [nearest_reward(landings, (-d * math.sin(a), -d * math.cos(a)), BALL_START) for d in DISTANCES]
        print(f"  {degrees:7d} | " + " ".join(f"{r:5.2f}" for r in row), flush=True)


def construction_arg(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a construction is comma-separated tool options, got {text!r}") from None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=2_000_000, help="idealised one-rebound paths")
    parser.add_argument("--pool", type=int, default=2000, help="simulated candidates per construction (0: none)")
    parser.add_argument("--constructions", type=construction_arg, nargs="+", default=[(9, 6), (12, 6)])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--ball-restitution", type=float, default=RICOCHET_BALL.restitution,
                        help="the ball of the idealised bound (the simulator always uses the task's own)")
    args = parser.parse_args()
    started = time.time()
    ball = dataclasses.replace(RICOCHET_BALL, restitution=args.ball_restitution)
    print_best_reward_grid(f"One rebound, idealised upper bound, ball restitution {ball.restitution:g}",
                           one_rebound_landings(args.samples, ball, np.random.default_rng(args.seed)))
    for construction in args.constructions if args.pool > 0 else ():
        print_best_reward_grid(f"Simulated, construction {construction}, pool of {args.pool}",
                               simulated_landings(construction, args.pool, args.seed))
    print(f"\n{time.time() - started:.0f} s")


if __name__ == "__main__":
    main()
