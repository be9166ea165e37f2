"""Simulator step throughput: the vectorised step against a plain per-agent Python loop.

Measures ``PursuitSimulator.step`` (kinematics + capture + decay; no allocation) in
steps per second for (pursuers, evaders) = (10, 5), (100, 50), (1000, 500), with both
repulsion rules (``team``: evaders flee the pursuers of their own team, the default;
``all``: every evader scores every heading against every pursuer), and the same step
written as a plain per-agent Python loop for the two small sizes, in the same run. The
loop is checked to produce the same positions as the vectorised step before it is timed.
Then it times a 1000 x 500 pursuit of 1,000 steps (allocation excluded).

The state is a random scenario (model.md section 10 distributions, seed 0) after one
``hungarian`` allocation; ``capture_radius`` is set to 1e-6 so nothing is captured and
every step does the full work (the worst case).

Usage::

    /tmp/venv/bin/python benchmarks/bench_sim.py [--quick] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time

import numpy as np

import allocopt
from allocopt.sim import PursuitSimulator

SIZES = ((10, 5), (100, 50), (1000, 500))
TARGETS_ALL = {(10, 5): 6000, (100, 50): 1100, (1000, 500): 14}
C_REFERENCE_ALL = {(10, 5): 23900, (100, 50): 4290, (1000, 500): 56.6}


def make_sim(m: int, k: int, repulsion: str) -> PursuitSimulator:
    s = allocopt.random_scenario(m, k, rng=0, require_capacity=False)
    sim = PursuitSimulator(s, "hungarian", capture_radius=1e-6, repulsion=repulsion,
                           t_max=1e9)
    sim.reallocate("initial")
    return sim


def time_steps(sim: PursuitSimulator, min_time: float) -> tuple[float, int]:
    """Steps per second of ``sim.step`` over at least ``min_time`` seconds."""
    sim.step()  # warm up
    n, t0 = 0, time.perf_counter()
    batch = 1
    while True:
        for _ in range(batch):
            sim.step()
        n += batch
        el = time.perf_counter() - t0
        if el >= min_time:
            return n / el, n
        batch = min(batch * 2, 1000)


# ---------------------------------------------------------------------- the plain loop
class LoopState:
    """The simulator's state as Python lists, advanced by a per-agent loop."""

    def __init__(self, sim: PursuitSimulator):
        o = sim.options
        self.P = sim.pursuer_pos.tolist()
        self.E = sim.evader_pos.tolist()
        self.a = sim.assignment.tolist()
        self.cap = sim.captured.tolist()
        self.emo = sim.emotion.tolist()
        self.factor = sim.decay_factor[:, 0].tolist()
        self.offset = sim.decay_offset.tolist()
        self.vec = sim.ecf_vector.tolist()
        self.lo, self.span = sim.ecf_lo, sim.ecf_span
        self.dirs = sim.dirs.tolist()
        self.v_e, self.v_p, self.dt = o["v_e"], o["v_p"], o["dt"]
        self.radius, self.gamma, self.all = o["capture_radius"], o["force_scale"], \
            o["repulsion"] == "all"

    def step(self) -> None:
        P, E, a, dirs, dt = self.P, self.E, self.a, self.dirs, self.dt
        m, k = len(P), len(E)
        speed = []
        for i in range(m):
            f = sum(self.emo[i][q] * self.vec[q] for q in range(len(self.vec)))
            f01 = min(1.0, max(0.0, (f - self.lo) / self.span))
            speed.append(self.v_e + (self.v_p - self.v_e) * (0.5 + 0.5 * f01))
        team = [[] for _ in range(k)]
        for i in range(m):
            if a[i] >= 0:
                team[a[i]].append(i)
        newP = [p[:] for p in P]
        for i in range(m):
            j = a[i]
            if j < 0:
                continue
            s = speed[i] * dt
            best, bq = math.inf, 0
            for q, (ux, uy) in enumerate(dirs):
                d = max(math.hypot(P[i][0] + s * ux - E[j][0], P[i][1] + s * uy - E[j][1]),
                        1e-9)
                if d < best * (1 - 1e-12):
                    best, bq = d, q
            newP[i] = [P[i][0] + s * dirs[bq][0], P[i][1] + s * dirs[bq][1]]
        newE = [e[:] for e in E]
        se = self.v_e * dt
        for j in range(k):
            if self.cap[j]:
                continue
            who = team[j] if (team[j] and not self.all) else range(m)
            best, bq = math.inf, 0
            for q, (ux, uy) in enumerate(dirs):
                cx, cy = E[j][0] + se * ux, E[j][1] + se * uy
                f = 0.0
                for i in who:
                    f += 1.0 / max(math.hypot(cx - P[i][0], cy - P[i][1]), 1e-9)
                f *= self.gamma
                if f < best * (1 - 1e-12):
                    best, bq = f, q
            newE[j] = [E[j][0] + se * dirs[bq][0], E[j][1] + se * dirs[bq][1]]
        self.P, self.E = newP, newE
        for i in range(m):  # capture
            j = a[i]
            if j >= 0 and not self.cap[j] and math.hypot(newP[i][0] - newE[j][0],
                                                         newP[i][1] - newE[j][1]) <= self.radius:
                self.cap[j] = True
        for i in range(m):  # decay
            for q in range(len(self.emo[i])):
                self.emo[i][q] = self.emo[i][q] * self.factor[i] + self.offset[i][q]


def check_loop(m: int, k: int, repulsion: str, steps: int = 5) -> float:
    sim = make_sim(m, k, repulsion)
    loop = LoopState(sim)
    for _ in range(steps):
        sim.step()
        loop.step()
    return float(max(np.abs(sim.pursuer_pos - np.array(loop.P)).max(),
                     np.abs(sim.evader_pos - np.array(loop.E)).max()))


def time_loop(sim: PursuitSimulator, min_time: float) -> float:
    loop = LoopState(sim)
    n, t0 = 0, time.perf_counter()
    while True:
        loop.step()
        n += 1
        el = time.perf_counter() - t0
        if el >= min_time:
            return n / el


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter timings")
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    args = ap.parse_args(argv)
    min_time = 0.5 if args.quick else 2.0
    rows = []
    for m, k in SIZES:
        for rep in ("team", "all"):
            sim = make_sim(m, k, rep)
            sps, _ = time_steps(sim, min_time)
            row = {"pursuers": m, "evaders": k, "repulsion": rep, "steps_per_s": sps}
            if m <= 100:
                row["loop_max_abs_diff"] = check_loop(m, k, rep)
                row["loop_steps_per_s"] = time_loop(make_sim(m, k, rep), min_time)
                row["speedup"] = sps / row["loop_steps_per_s"]
            if rep == "all":
                row["target_steps_per_s"] = TARGETS_ALL[(m, k)]
                row["c_reference_steps_per_s"] = C_REFERENCE_ALL[(m, k)]
            rows.append(row)
            print(_line(row), file=sys.stderr, flush=True)
    sim = make_sim(1000, 500, "team")
    t0 = time.perf_counter()
    for _ in range(1000):
        sim.step()
    pursuit_s = time.perf_counter() - t0
    print(f"1000 x 500 pursuit, 1,000 steps (team repulsion, allocation excluded): "
          f"{pursuit_s:.2f} s (target < 10 s)", file=sys.stderr)
    doc = {"rows": rows, "pursuit_1000x500_1000_steps_s": pursuit_s,
           "python": platform.python_version(), "numpy": np.__version__,
           "machine": platform.machine()}
    if args.json:
        print(json.dumps(doc, indent=2))
    return 0


def _line(r: dict) -> str:
    s = (f"({r['pursuers']:>4}, {r['evaders']:>3}) repulsion={r['repulsion']:<4} "
         f"vectorised {r['steps_per_s']:>9.1f} steps/s")
    if "loop_steps_per_s" in r:
        s += (f" | loop {r['loop_steps_per_s']:>8.1f} steps/s, speedup {r['speedup']:6.1f}x"
              f" (same positions to {r['loop_max_abs_diff']:.1e})")
    if "target_steps_per_s" in r:
        s += f" | target >= {r['target_steps_per_s']:g}"
    return s


if __name__ == "__main__":
    sys.exit(main())
