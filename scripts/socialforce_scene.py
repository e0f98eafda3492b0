#!/usr/bin/env python3
"""Pedestrian trajectories from an independent crowd model, for checking the tracker on motion
that is neither in ../shared/ nor from lidartrack's own simulator.

PySocialForce (Gao's implementation of the extended social force model of Helbing & Molnár 1998
and Moussaïd et al. 2010, with group coherence, repulsion and gaze forces) walks groups of two
and three people, side by side as groups walk, across a square in waves from all four sides,
crossing each other in the middle. Written as `t,id,x,y` (seconds, metres), the format
`lidartrack compare --trajectories` reads.

    python3 -m venv sf && sf/bin/pip install pysocialforce==1.1.2
    sf/bin/python scripts/socialforce_scene.py --seed 1 --out sf1.csv
"""

import argparse
import tempfile

import numpy as np
import pysocialforce as psf

STEP_S = 0.1
SIDE_M = 24.0


def wave(rng, start_id):
    """One wave: a group from each side, heading to the opposite side."""
    states, groups = [], []
    half = SIDE_M / 2
    for side in range(4):
        size = int(rng.choice([2, 2, 3]))
        speed = rng.uniform(1.0, 1.4)
        along = rng.uniform(-half / 2, half / 2)
        ang = side * np.pi / 2
        d = np.array([np.cos(ang), np.sin(ang)])  # walking direction
        n = np.array([-d[1], d[0]])  # side by side across it
        start = -d * half + n * along
        goal = d * (half + 4.0) + n * along
        members = []
        for k in range(size):
            offset = (k - (size - 1) / 2) * rng.uniform(0.55, 0.75)
            p = start + n * offset - d * rng.uniform(0.0, 0.3)
            g = goal + n * offset
            v = d * speed
            members.append(len(states))
            states.append([p[0], p[1], v[0], v[1], g[0], g[1]])
        groups.append(members)
    return np.array(states), groups


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--waves", type=int, default=4, help="waves of four groups, 15 s apart")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    cfg = tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False)
    # PySocialForce reads the pedestrians' step and radius from the top level of its config
    # and the group switch from [scene].
    cfg.write(
        "step_width = %g\nagent_radius = 0.3\nmax_speed_multiplier = 1.3\ntau = 0.5\n"
        "[scene]\nenable_group = true\nresolution = 10\n" % STEP_S
    )
    cfg.close()
    rows = []
    wave_s = 15.0
    for w in range(args.waves):
        states, groups = wave(rng, w * 100)
        sim = psf.Simulator(states, groups=groups, obstacles=None, config_file=cfg.name)
        steps = int(30.0 / STEP_S)
        sim.step(steps)
        traj = sim.get_states()[0]  # [steps + 1, n, 7]
        t0 = w * wave_s
        for k in range(traj.shape[0]):
            for i in range(traj.shape[1]):
                x, y = traj[k, i, 0], traj[k, i, 1]
                if abs(x) <= SIDE_M / 2 + 2 and abs(y) <= SIDE_M / 2 + 2:
                    rows.append((t0 + k * STEP_S, w * 100 + i + 1, x, y))
    rows.sort()
    with open(args.out, "w") as f:
        f.write("t,id,x,y\n")
        for t, i, x, y in rows:
            f.write(f"{t:.4f},{i},{x:.4f},{y:.4f}\n")


if __name__ == "__main__":
    main()
