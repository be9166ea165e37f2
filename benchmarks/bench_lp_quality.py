"""Quality and speed of ``lp``'s repaired allocation against the exact ``milp``.

Seeded random coalition instances (:func:`formulations.testing.random_coalition`, the
distributions of spec/model.md section 10): capability integer 1..5, demand integer 1..10,
cost = 0.5 distance / max distance + 0.5 wage / 2.

* (50, 20) and (200, 50): mean and worst relative gap of lp's allocation to the milp
  optimum, mean times (lp with each LP solver, first solve on a fresh instance, i.e.
  including cvxpy compilation), and the time ratio lp / milp.
* (1000, 200): milp with a 30 s limit against lp (the target: lp better than the incumbent
  in under 2 s).

Run: ``python benchmarks/bench_lp_quality.py``
"""

from __future__ import annotations

import sys

import numpy as np

import allocopt
from formulations.testing import random_coalition

SEED = 20261212
CASES = [((50, 20), 10), ((200, 50), 6)]
SOLVERS = ("CLARABEL", "HIGHS")


def main() -> int:
    seeds = np.random.SeedSequence(SEED)
    for solver in SOLVERS:  # import and warm up the solvers before timing
        allocopt.make("lp", solver=solver).solve(random_coalition(6, 2, 0))
    allocopt.solve(random_coalition(6, 2, 0), "milp")
    print(
        f"{'size':>9} {'solver':>9} {'n':>3} {'mean_gap':>9} {'worst_gap':>9} "
        f"{'lp_s':>8} {'milp_s':>8} {'lp/milp':>8} {'lp_bound_gap':>12}"
    )
    for (m, k), n in CASES:
        problems = [random_coalition(m, k, np.random.default_rng(s)) for s in seeds.spawn(n)]
        exact = [allocopt.solve(p, "milp", time_limit=120) for p in problems]
        assert all(e.status == "optimal" for e in exact), [e.status for e in exact]
        t_milp = np.mean([e.solve_time_s for e in exact])
        for solver in SOLVERS:
            lps = [allocopt.make("lp", solver=solver).solve(p) for p in problems]
            assert all(p.is_feasible(a.assignment) for p, a in zip(problems, lps, strict=True))
            gaps = [
                (a.objective - e.objective) / e.objective for a, e in zip(lps, exact, strict=True)
            ]
            bgap = [
                (e.objective - a.lower_bound) / e.objective for a, e in zip(lps, exact, strict=True)
            ]
            t_lp = np.mean([a.solve_time_s for a in lps])
            print(
                f"{f'{m}x{k}':>9} {solver:>9} {n:3d} {np.mean(gaps):9.2%} "
                f"{np.max(gaps):9.2%} {t_lp:8.3f} {t_milp:8.3f} {t_lp / t_milp:8.3f} "
                f"{np.mean(bgap):12.2%}"
            )
    m, k = 1000, 200
    p = random_coalition(m, k, np.random.default_rng(seeds.spawn(1)[0]))
    big = allocopt.solve(p, "milp", time_limit=30)
    gap = (
        None
        if big.objective is None or big.lower_bound is None
        else ((big.objective - big.lower_bound) / abs(big.objective))
    )
    print(
        f"\n1000x200 milp (30 s limit): status {big.status}, objective {big.objective}, "
        f"dual bound {big.lower_bound}, gap {gap if gap is None else f'{gap:.2%}'}, "
        f"time {big.solve_time_s:.1f} s"
    )
    for solver in SOLVERS:
        a = allocopt.make("lp", solver=solver).solve(p)
        better = big.objective is None or a.objective < big.objective
        print(
            f"1000x200 lp {solver:>8}: status {a.status}, objective {a.objective:.4f}, "
            f"LP bound {a.lower_bound:.4f}, time {a.solve_time_s:.2f} s "
            f"(LP {a.info['lp_time_s']:.2f} s, repair {a.info.get('repair_time_s', 0):.2f} s), "
            f"better than the milp incumbent: {better}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
