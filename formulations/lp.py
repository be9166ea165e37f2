"""``lp``: the LP relaxation of the coalition problem (``spec/model.md`` 5.3), in cvxpy.

The relaxation ``0 <= x <= 1`` has one variable per *allowed* pair (forbidden pairs get no
variable: that is the fixed mask), the cost vector as a cvxpy ``Parameter`` (DPP: the
objective is ``c @ x``, linear in the parameter, so cvxpy's parameter tensor is ``n x n``
sparse, never the ``(mk)^2`` tensor of ``sum(multiply(C, X))``). ``x <= 1`` is implied by
``sum_j x_ij <= 1`` and ``x >= 0``, so it is not stated. The compiled program is cached on
the instance, keyed by the structure (shape, capability, demand, upper, assign_all, forbidden
mask): a re-solve with a new cost matrix of the same structure only sets the parameter and
calls the solver (``compile_count`` counts the programs built).

Large problems (more than ``cg_threshold`` allowed pairs, option ``column_generation``) are
solved by **column generation** instead: the LP over each pursuer's ``cg_columns`` cheapest
evaders and each evader's cheapest pursuers up to twice its demand, then every allowed pair
is priced with the duals and those of negative reduced cost are added, until none is left
(the restricted optimum is then the LP optimum). Each round compiles a small program; the
whole LP at 1000 x 200 is 200,000 variables, where an interior-point solve alone takes
about 8 s, against about 0.5 s for the three rounds of 10,000 columns. The bound reported
is the Lagrangian bound of the final duals (valid whatever their accuracy), capped by the
restricted LP value.

The LP value is reported as ``lower_bound`` (recomputed from the cost). If the LP optimum
is integral (within ``int_tol``) it is the integer optimum: status ``optimal``. Otherwise the
**repair heuristic** below builds a feasible integer allocation: status ``feasible`` with
``info["gap"] = (objective - bound) / |bound|`` (``optimal`` when that gap is within
``opt_tol``).

Repair heuristic (integer capabilities and demands, non-negative costs, no ``assign_all``,
the benchmark case; "DP" is an exact min-cost cover of one evader's demand, a 0/1 knapsack
dynamic programme over team capability among the cheapest candidates of each capability
value, within the evader's upper bound):

1. **Price-guided construction.** ``pi_i`` = the LP dual of pursuer ``i``'s constraint
   (the value of that pursuer to the whole allocation), ``mu_j`` = the dual of evader ``j``'s
   demand. Evaders in descending ``mu_j * demand_j`` (ties: index) each take the DP team
   under the priced costs ``cost_ij + pi_i`` among the pursuers still free.
2. **Single-team re-optimisation.** Each team is replaced by the DP team (true costs)
   among the free pursuers and its own members when that is cheaper.
3. **Pairwise re-optimisation.** For evader ``j`` and each *neighbour* ``j2`` (a team
   holding one of ``j``'s ``neighbours`` cheapest pursuers by cost per capability), both
   teams are released, ``j`` then ``j2`` take their priced DP teams, ``j`` is re-optimised
   with true costs; the change is kept when the two teams cost less. Pairs already tried
   with unchanged teams are skipped; rounds repeat until nothing improves (at most
   ``repair_rounds``).

Unit capabilities (every allowed pair contributes 1: team-size quotas, one-to-one
assignment): the program is a transportation problem whose LP is integral, but an
interior-point solution may sit in the middle of a face of optima; it is then solved exactly
by ``linear_sum_assignment`` on evader slots (``_unit_exact``), so the repair reaches the LP
bound.

General case (fractional capabilities, negative costs, ``assign_all``, e.g. GAP): pursuers
the LP assigns integrally are fixed; each short evader is then covered greedily by the free
pursuer of least priced cost per useful capability ``(cost_ij + pi_i) / min(a_ij, residual)``
(within the upper bound); with ``assign_all`` the remaining pursuers go, in descending LP
weight, to the allowed evader with room of largest LP weight then least cost; a pass then
drops members whose cost is positive and whose team stays covered without them.

When the repair cannot complete a feasible allocation although the LP was feasible, the
exact ``milp`` is called with ``fallback_time_limit`` seconds (``info["fallback"]``), and its
status is reported (``limit`` with no allocation is reported as such, never a partial answer).
An infeasible LP proves the integer problem infeasible: status ``infeasible`` naming the
evaders (:func:`formulations.milp.diagnose_infeasible`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from allocopt.problem import AllocationProblem

from .base import Formulation, Option, Outcome
from .milp import MILP, CoalitionMatrices, coalition_matrices, diagnose_infeasible

__all__ = ["LPRelaxation", "repair"]


# ---------------------------------------------------------------------------- DP cover
def _integer_case(problem: AllocationProblem, max_states: int = 4000) -> int | None:
    """``max capability`` when the DP repair applies, else None."""
    fin = np.isfinite(problem.cost)
    capm = problem.capability_matrix
    if problem.assign_all or (problem.cost[fin] < 0).any():
        return None
    vals = capm[fin]
    if not np.allclose(vals, np.round(vals)) or not np.allclose(
        problem.demand, np.round(problem.demand)
    ):
        return None
    up = problem.upper[np.isfinite(problem.upper)]
    if not np.allclose(up, np.round(up)):
        return None
    maxcap = int(round(vals.max())) if vals.size else 1
    if problem.demand.max() + maxcap > max_states:
        return None
    return max(maxcap, 1)


def _dp_cover(
    items: list[tuple[float, int, int]], demand: float, upper: float, maxcap: int
) -> tuple[list[int] | None, float]:
    """0/1 knapsack cover: items (cost, cap, id); min cost with demand <= sum cap <= upper."""
    if demand <= 1e-9:
        return [], 0.0
    lo = int(np.ceil(demand - 1e-9))
    size = lo + maxcap
    hi = size - 1 if upper == float("inf") else int(min(np.floor(upper + 1e-9), size - 1))
    if lo > hi or not items:
        return None, float("inf")
    inf = float("inf")
    dp = [inf] * size
    dp[0] = 0.0
    takes = []
    for c, a, _ in items:
        took = 0
        for s in range(size - 1, a - 1, -1):
            v = dp[s - a] + c
            if v < dp[s]:
                dp[s] = v
                took |= 1 << s
        takes.append(took)
    window = dp[lo : hi + 1]
    total = min(window)
    if total == inf:
        return None, inf
    s = lo + window.index(total)
    out = []
    for t in range(len(items) - 1, -1, -1):
        if takes[t] >> s & 1:
            out.append(items[t][2])
            s -= items[t][1]
    return out, total


def _repair_integer(
    problem: AllocationProblem,
    pi: np.ndarray,
    mu: np.ndarray,
    maxcap: int,
    rounds: int,
    neighbours: int,
) -> np.ndarray | None:
    m, k = problem.shape
    C = problem.cost
    A = np.rint(problem.capability_matrix).astype(int)
    d, u = problem.demand.tolist(), problem.upper.tolist()
    fin = np.isfinite(C)
    Cp = C + pi[:, None]
    Ct, Cpt = C.T.tolist(), Cp.T.tolist()
    # per evader and capability value: allowed pursuers sorted by true and by priced cost
    groups: list[list[tuple[int, list[int], list[int]]]] = []
    for j in range(k):
        rows = np.flatnonzero(fin[:, j] & (A[:, j] > 0))
        g = []
        for v in np.unique(A[rows, j]).tolist():
            ids = rows[A[rows, j] == v]
            g.append(
                (
                    int(v),
                    ids[np.argsort(C[ids, j], kind="stable")].tolist(),
                    ids[np.argsort(Cp[ids, j], kind="stable")].tolist(),
                )
            )
        groups.append(g)
    owner = [-1] * m
    members: list[list[int]] = [[] for _ in range(k)]

    def best(j: int, priced: bool, own: bool) -> tuple[list[int] | None, float]:
        if d[j] <= 1e-9:
            return [], 0.0
        cost = Cpt[j] if priced else Ct[j]
        items = []
        for v, by_cost, by_priced in groups[j]:
            need = -(-int(np.ceil(d[j] - 1e-9)) // v)
            for i in by_priced if priced else by_cost:
                o = owner[i]
                if o == -1 or (own and o == j):
                    items.append((cost[i], v, i))
                    need -= 1
                    if need == 0:
                        break
        return _dp_cover(items, d[j], u[j], maxcap)

    def set_team(j: int, ids: list[int]) -> None:
        for i in members[j]:
            owner[i] = -1
        members[j] = list(ids)
        for i in ids:
            owner[i] = j

    def team_cost(j: int) -> float:
        col = Ct[j]
        return sum(col[i] for i in members[j])

    version = [0] * k

    def reopt(j: int) -> bool:
        sel, total = best(j, False, True)
        if sel is not None and total < team_cost(j) - 1e-9:
            set_team(j, sel)
            version[j] += 1
            return True
        return False

    # 1. price-guided construction
    for j in np.lexsort((np.arange(k), -(mu * problem.demand))).tolist():
        sel, _ = best(j, True, False)
        if sel is None:
            return None
        set_team(j, sel)
    # 2. single-team re-optimisation
    for j in range(k):
        reopt(j)
    # 3. pairwise re-optimisation
    ratio = np.where(fin, C / np.maximum(A, 1e-12), np.inf)
    nb = min(neighbours, m)
    cheap = np.argsort(ratio, axis=0, kind="stable")[:nb].T.tolist()
    seen: set[tuple[int, int, int, int]] = set()
    for _ in range(rounds):
        changed = False
        for j in range(k):
            for j2 in sorted({owner[i] for i in cheap[j]} - {-1, j}):
                a, b = min(j, j2), max(j, j2)
                key = (a, b, version[a], version[b])
                if key in seen:
                    continue
                seen.add(key)
                before = team_cost(j) + team_cost(j2)
                saved = (members[j][:], members[j2][:])
                set_team(j, [])
                set_team(j2, [])
                ok = True
                for jj in (j, j2):
                    sel, _ = best(jj, True, False)
                    if sel is None:
                        ok = False
                        break
                    set_team(jj, sel)
                if ok:
                    reopt(j)
                if ok and team_cost(j) + team_cost(j2) < before - 1e-9:
                    version[j] += 1
                    version[j2] += 1
                    changed = True
                else:
                    set_team(j, [])
                    set_team(j2, [])
                    set_team(j, saved[0])
                    set_team(j2, saved[1])
        if not changed:
            break
    return np.array(owner, dtype=int)


def _repair_general(
    problem: AllocationProblem, X: np.ndarray, pi: np.ndarray, int_tol: float
) -> np.ndarray | None:
    m, k = problem.shape
    C = problem.cost
    A = problem.capability_matrix
    d, u = problem.demand, problem.upper
    fin = np.isfinite(C)
    assign = np.full(m, -1, dtype=int)
    fixed = X.max(axis=1) >= 1 - int_tol
    assign[fixed] = X[fixed].argmax(axis=1)
    rows = np.flatnonzero(assign >= 0)
    team = np.bincount(assign[rows], weights=A[rows, assign[rows]], minlength=k)
    tol = 1e-9
    # cover short evaders, most short first
    short = d - team
    for j in np.lexsort((np.arange(k), -short)):
        while team[j] < d[j] - tol:
            r = d[j] - team[j]
            ok = (assign < 0) & fin[:, j] & (A[:, j] > 0) & (team[j] + A[:, j] <= u[j] + tol)
            if not ok.any():
                return None
            score = np.where(ok, (C[:, j] + pi) / np.minimum(A[:, j], r), np.inf)
            i = int(np.argmin(score))
            assign[i] = j
            team[j] += A[i, j]
    if problem.assign_all:
        free = np.flatnonzero(assign < 0)
        for i in free[np.argsort(-X[free].max(axis=1), kind="stable")]:
            ok = fin[i] & (team + A[i] <= u + tol)
            if not ok.any():
                return None
            j = int(np.lexsort((C[i], -X[i], ~ok))[0])
            assign[i] = j
            team[j] += A[i, j]
    else:
        # drop members with positive cost that their team does not need (costliest first)
        rows = np.flatnonzero(assign >= 0)
        for i in rows[np.argsort(-C[rows, assign[rows]], kind="stable")]:
            j = assign[i]
            if C[i, j] > 0 and team[j] - A[i, j] >= d[j] - tol:
                assign[i] = -1
                team[j] -= A[i, j]
    return assign


def _unit_exact(problem: AllocationProblem) -> np.ndarray | None:
    """Exact integer optimum when every allowed capability is 1 and the bounds are integers.

    The program is then a transportation problem (totally unimodular), solved by
    :func:`scipy.optimize.linear_sum_assignment` on evader slots: ``demand_j`` required
    slots (cost lowered by a constant that makes them all filled first), up to
    ``upper_j - demand_j`` optional slots, and one idle column per pursuer unless
    ``assign_all``.
    """
    from scipy.optimize import linear_sum_assignment

    m, k = problem.shape
    fin = np.isfinite(problem.cost)
    if not np.all(problem.capability_matrix[fin] == 1):
        return None
    d, u = problem.demand, np.minimum(problem.upper, m)
    if not (np.allclose(d, np.round(d)) and np.allclose(u, np.round(u))):
        return None
    d, u = np.round(d).astype(int), np.round(u).astype(int)
    if d.sum() > m:
        return None
    cols = np.r_[np.repeat(np.arange(k), d), np.repeat(np.arange(k), u - d)]
    required = np.r_[np.ones(d.sum(), bool), np.zeros((u - d).sum(), bool)]
    scale = float(np.abs(problem.cost[fin]).max(initial=0.0)) + 1.0
    big = 2.0 * scale * (m + 1)
    work = problem.cost[:, cols] - np.where(required, big, 0.0)[None, :]
    forbidden = ~fin[:, cols]
    work = np.where(forbidden, 3.0 * big * (m + 1), work)
    if not problem.assign_all:
        work = np.hstack([work, np.zeros((m, m))])
    if work.shape[1] < m and problem.assign_all:
        return None
    rows, cidx = linear_sum_assignment(work)
    assign = np.full(m, -1, dtype=int)
    real = cidx < cols.size
    if (forbidden[rows[real], cidx[real]]).any():
        return None
    assign[rows[real]] = cols[cidx[real]]
    return assign if problem.is_feasible(assign) else None


def repair(
    problem: AllocationProblem,
    X: np.ndarray,
    pi: np.ndarray,
    mu: np.ndarray,
    *,
    rounds: int = 5,
    neighbours: int = 3,
    int_tol: float = 1e-6,
) -> np.ndarray | None:
    """Round an LP solution ``X`` (m x k) to a feasible assignment, or None on failure.

    ``pi`` (m,) and ``mu`` (k,) are the LP duals of the pursuer and demand constraints.
    The heuristic is described in the module docstring.

    Examples
    --------
    >>> p = AllocationProblem([[1.0, 3.0], [2.0, 1.0], [2.0, 2.0]],
    ...                       capability=[2, 2, 1], demand=[3, 1])
    >>> X = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 0.0]])
    >>> repair(p, X, np.zeros(3), np.ones(2)).tolist()
    [0, 1, 0]
    """
    out = _unit_exact(problem)
    if out is not None:
        return out
    maxcap = _integer_case(problem)
    if maxcap is not None:
        out = _repair_integer(problem, pi, mu, maxcap, rounds, neighbours)
        if out is not None and problem.is_feasible(out):
            return out
    out = _repair_general(problem, X, pi, int_tol)
    if out is not None and problem.is_feasible(out):
        return out
    return None


# ---------------------------------------------------------------------------- formulation
class _Program:
    """A compiled cvxpy LP for one problem structure."""

    def __init__(self, problem: AllocationProblem, cm: CoalitionMatrices):
        import cvxpy as cp

        m, k = problem.shape
        n = cm.cost.size
        self.cm = cm
        self.x = cp.Variable(n, nonneg=True)
        self.c = cp.Parameter(n)
        self.c.value = cm.cost
        x = self.x
        rows = cm.pursuer @ x
        self.pursuer_con = rows == 1 if problem.assign_all else rows <= 1
        cons = [self.pursuer_con]
        need = np.flatnonzero(problem.demand > 0)
        self.need = need
        self.demand_con = None
        if need.size:
            self.demand_con = cm.evader[need] @ x >= problem.demand[need]
            cons.append(self.demand_con)
        capped = np.flatnonzero(np.isfinite(problem.upper))
        self.capped = capped
        self.upper_con = None
        if capped.size:
            self.upper_con = cm.evader[capped] @ x <= problem.upper[capped]
            cons.append(self.upper_con)
        self.problem = cp.Problem(cp.Minimize(self.c @ x), cons)
        assert self.problem.is_dpp()

    def duals(self, m: int, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """cvxpy's duals ``(y_pursuer (m,), y_demand (k,), y_upper (k,))``.

        cvxpy's Lagrangian adds ``+y (lhs - rhs)`` for ``lhs <= rhs`` and ``lhs == rhs``
        and ``+y (rhs - lhs)`` for ``lhs >= rhs``, so the reduced cost of pair ``(i, j)``
        is ``c_ij + y_p[i] - a_ij y_d[j] + a_ij y_u[j]``.
        """
        def val(con, size, idx=None):
            out = np.zeros(size)
            if con is None or con.dual_value is None:
                return out
            v = np.asarray(con.dual_value, dtype=float).reshape(-1)
            if idx is None:
                out[:] = v
            else:
                out[idx] = v
            return out

        return (val(self.pursuer_con, m), val(self.demand_con, k, self.need),
                val(self.upper_con, k, self.capped))


def _structure_key(problem: AllocationProblem) -> tuple:
    return (
        problem.shape,
        problem.assign_all,
        problem.capability.shape,
        problem.capability.tobytes(),
        problem.demand.tobytes(),
        problem.upper.tobytes(),
        np.packbits(np.isfinite(problem.cost)).tobytes(),
    )


class LPRelaxation(Formulation):
    """LP relaxation of the coalition problem (cvxpy), repaired to an integer allocation.

    Options
    -------
    solver : {"CLARABEL", "HIGHS"}, default "CLARABEL"
    warm_start : bool, default True
        Passed to cvxpy (HiGHS warm start; Clarabel reuses its solver object).
    int_tol : float, default 1e-6
        An LP solution within this of 0/1 everywhere is integral.
    opt_tol : float, default 1e-6
        A repaired allocation within this relative gap of the LP bound is ``optimal``.
    repair_rounds : int, default 5
        Maximum rounds of pairwise re-optimisation.
    neighbours : int, default 3
        How many of an evader's cheapest pursuers name its neighbour teams.
    fallback_time_limit : float, default 10
        Seconds for the exact MILP when the repair fails on a feasible LP.
    max_cached : int, default 4
        Compiled programs kept (one per problem structure).

    Attributes
    ----------
    compile_count : int
        Programs built so far (a re-solve of a cached structure does not add one).

    Examples
    --------
    >>> import allocopt
    >>> p = allocopt.AllocationProblem([[1.0, 3.0], [2.0, 1.0], [2.0, 2.0]],
    ...                                capability=[2, 2, 1], demand=[3, 1])
    >>> f = allocopt.make("lp")
    >>> a = f.solve(p)
    >>> a.assignment.tolist(), round(a.objective, 6), a.status
    ([0, 1, 0], 4.0, 'feasible')
    >>> bool(a.lower_bound <= a.objective)
    True
    >>> p2 = allocopt.AllocationProblem([[3.0, 1.0], [2.0, 1.0], [2.0, 2.0]],
    ...                                 capability=[2, 2, 1], demand=[3, 1])
    >>> _ = f.solve(p2); f.compile_count
    1
    """

    name = "lp"
    summary = "LP relaxation (cvxpy + Clarabel), repaired to an integer team"
    guarantees_capacity = True
    options = (
        Option("solver", "CLARABEL", str, "LP solver", choices=("CLARABEL", "HIGHS")),
        Option("warm_start", True, bool, "warm start / solver reuse"),
        Option("int_tol", 1e-6, float, "integrality tolerance", low=0, high=0.5),
        Option("opt_tol", 1e-6, float, "relative gap counted as optimal", low=0),
        Option("repair_rounds", 5, int, "pairwise re-optimisation rounds", low=0),
        Option("neighbours", 3, int, "cheapest pursuers naming neighbour teams", low=1),
        Option("fallback_time_limit", 10.0, float, "MILP fallback seconds", low=0, low_open=True),
        Option("max_cached", 4, int, "compiled programs kept", low=1),
        Option("column_generation", "auto", str, "price out pairs instead of one full LP",
               choices=("auto", "on", "off")),
        Option("cg_threshold", 5_000, int, "allowed pairs above which 'auto' generates columns",
               low=0),
        Option("cg_columns", 10, int, "cheapest evaders per pursuer in the first LP", low=1),
        Option("cg_max_rounds", 30, int, "column generation rounds at most", low=1),
    )

    def __init__(self, **options: Any):
        super().__init__(**options)
        self._cache: dict[tuple, _Program] = {}
        self.compile_count = 0

    def _program(self, problem: AllocationProblem) -> _Program:
        key = _structure_key(problem)
        prog = self._cache.get(key)
        if prog is None:
            prog = _Program(problem, coalition_matrices(problem))
            self.compile_count += 1
            if len(self._cache) >= self.params["max_cached"]:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = prog
        else:
            self._cache[key] = self._cache.pop(key)  # most recently used last
            fin = np.isfinite(problem.cost)
            prog.cm = CoalitionMatrices(
                prog.cm.rows, prog.cm.cols, problem.cost[fin], prog.cm.pursuer, prog.cm.evader
            )
        prog.c.value = prog.cm.cost
        return prog

    def _solve_full(self, problem: AllocationProblem, info: dict):
        """The LP over every allowed pair, with the cached DPP program.

        Returns ``(X, bound, pi, mu, exact)``, None when infeasible, or the cvxpy status
        string when the solver gave no solution.
        """
        import cvxpy as cp

        m, k = problem.shape
        prog = self._program(problem)
        prog.problem.solve(solver=self.params["solver"], warm_start=self.params["warm_start"])
        status = prog.problem.status
        info["lp_status"] = status
        if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            return None
        if prog.x.value is None:
            return status
        cm = prog.cm
        xv = np.clip(prog.x.value, 0.0, 1.0)
        X = np.zeros((m, k))
        X[cm.rows, cm.cols] = xv
        y_p, y_d, _ = prog.duals(m, k)
        return X, float(cm.cost @ xv), np.abs(y_p), np.abs(y_d), True

    def _initial_columns(self, problem: AllocationProblem) -> np.ndarray:
        """Boolean (m, k) mask: each pursuer's ``cg_columns`` cheapest allowed evaders, and
        each evader's cheapest pursuers until their capability reaches twice its demand."""
        m, k = problem.shape
        fin = np.isfinite(problem.cost)
        cost = np.where(fin, problem.cost, np.inf)
        mask = np.zeros((m, k), dtype=bool)
        c = min(k, self.params["cg_columns"])
        near = np.argpartition(cost, c - 1, axis=1)[:, :c] if c < k else np.tile(np.arange(k),
                                                                               (m, 1))
        mask[np.arange(m)[:, None], near] = True
        order = np.argsort(cost, axis=0, kind="stable")  # per evader, cheapest first
        capm = np.where(fin, problem.capability_matrix, 0.0)
        cum = np.cumsum(np.take_along_axis(capm, order, axis=0), axis=0)
        # keep the cheapest pursuers up to (and including) the one reaching 2 x demand
        before = np.vstack([np.zeros((1, k)), cum[:-1]])
        take = before < 2.0 * problem.demand[None, :]
        rows = order[take]
        cols = np.broadcast_to(np.arange(k), (m, k))[take]
        mask[rows, cols] = True
        return mask & fin

    def _solve_columns(self, problem: AllocationProblem, info: dict):
        """The same LP by column generation: solve over a subset of pairs, price every
        allowed pair with the duals, add those of negative reduced cost, repeat.

        At convergence (no negative reduced cost) the restricted optimum is the LP optimum.
        The reported bound is the smaller of the restricted LP value and the Lagrangian
        bound of the final duals, ``-sum(y_p) + d . y_d - U . y_u + sum_ij min(0, rc_ij)``
        (over allowed pairs, with ``0 <= x_ij <= 1``), which is a valid lower bound on the
        0/1 optimum for any duals of the right signs: approximate interior-point duals, or
        stopping at ``cg_max_rounds``, cannot make it invalid.
        """
        import cvxpy as cp

        m, k = problem.shape
        fin = np.isfinite(problem.cost)
        capm = problem.capability_matrix
        cost = np.where(fin, problem.cost, 0.0)
        mask = self._initial_columns(problem)
        scale = 1.0 + float(np.abs(cost).max(initial=0.0))
        tol = 1e-7 * scale
        rounds = 0
        while True:
            rounds += 1
            sub = AllocationProblem(np.where(mask, problem.cost, np.inf),
                                    capability=problem.capability, demand=problem.demand,
                                    upper=problem.upper, assign_all=problem.assign_all)
            prog = _Program(sub, coalition_matrices(sub))
            self.compile_count += 1
            prog.problem.solve(solver=self.params["solver"])
            status = prog.problem.status
            info["lp_status"] = status
            if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE) or prog.x.value is None:
                if mask.sum() == fin.sum():
                    return None if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE) else status
                # the restricted program is too small: take every allowed pair
                info["cg_fallback"] = "restricted LP infeasible; full column set"
                mask = fin.copy()
                continue
            y_p, y_d, y_u = prog.duals(m, k)
            rc = cost + y_p[:, None] + capm * (y_u - y_d)[None, :]
            add = fin & ~mask & (rc < -tol)
            if not add.any() or rounds >= self.params["cg_max_rounds"]:
                break
            mask |= add
        xv = np.clip(prog.x.value, 0.0, 1.0)
        cm = prog.cm
        X = np.zeros((m, k))
        X[cm.rows, cm.cols] = xv
        if not problem.assign_all:  # inequality duals must be >= 0 (equality ones are free)
            y_p = np.maximum(y_p, 0.0)
        y_d, y_u = np.maximum(y_d, 0.0), np.maximum(y_u, 0.0)
        lagr = -y_p.sum()
        up = np.where(np.isfinite(problem.upper), problem.upper, 0.0)
        rc = cost + y_p[:, None] + capm * (y_u - y_d)[None, :]
        lagr += float(problem.demand @ y_d - up @ y_u + np.minimum(rc, 0.0)[fin].sum())
        primal = float(cm.cost @ xv)
        info.update(cg_rounds=rounds, cg_columns=int(mask.sum()), cg_converged=not add.any(),
                    lp_value=primal)
        return X, min(lagr, primal), np.abs(y_p), y_d, not add.any()

    def _solve(self, problem: AllocationProblem) -> Outcome:
        import cvxpy as cp

        m, k = problem.shape
        reasons = problem.obvious_infeasibility()
        if reasons:
            return self.infeasible_outcome(problem, reasons)
        if not np.isfinite(problem.cost).any():  # nothing allowed, nothing needed
            return Outcome(np.full(m, -1), "optimal", "no allowed pair and no demand", 0.0)
        info: dict[str, Any] = {}
        n_allowed = int(np.isfinite(problem.cost).sum())
        cg = self.params["column_generation"]
        use_cg = cg == "on" or (cg == "auto" and n_allowed > self.params["cg_threshold"])
        t0 = time.perf_counter()
        try:
            if use_cg:
                lp = self._solve_columns(problem, info)
            else:
                lp = self._solve_full(problem, info)
        except cp.error.SolverError as exc:
            return Outcome(None, "error", f"LP solver failed: {exc}", info=info)
        info["lp_time_s"] = time.perf_counter() - t0
        info["compile_count"] = self.compile_count
        if lp is None:  # the LP is infeasible, so is the integer problem
            return self.infeasible_outcome(problem, diagnose_infeasible(problem))
        if isinstance(lp, str):
            return Outcome(None, "error", f"LP solver returned {lp}", info=info)
        X, bound, pi, mu, integral = lp
        int_tol = self.params["int_tol"]
        info["lp_fractional"] = int(((X > int_tol) & (X < 1 - int_tol)).sum())
        if info["lp_fractional"] == 0:
            a = np.where(X.max(axis=1) > 0.5, X.argmax(axis=1), -1)
            if problem.is_feasible(a) and integral:
                info["gap"] = 0.0
                return Outcome(a, "optimal", "the LP optimum is integral", bound, info)
        t0 = time.perf_counter()
        a = repair(
            problem,
            X,
            pi,
            mu,
            rounds=self.params["repair_rounds"],
            neighbours=self.params["neighbours"],
            int_tol=int_tol,
        )
        info["repair_time_s"] = time.perf_counter() - t0
        if a is None:
            fb = MILP(time_limit=self.params["fallback_time_limit"]).solve(problem)
            info["fallback"] = f"milp: {fb.status}"
            msg = f"repair failed; exact MILP fallback ({fb.message})"
            out_a = (
                None
                if fb.status in ("infeasible", "error") or fb.objective is None
                else fb.assignment
            )
            if out_a is None:
                return Outcome(None, fb.status, msg, bound, info)
            obj = problem.objective_of(out_a)
            info["gap"] = (obj - bound) / max(abs(bound), 1e-12)
            status = (
                "optimal"
                if fb.status == "optimal"
                else ("limit" if fb.status == "limit" else "feasible")
            )
            return Outcome(out_a, status, msg, bound, info)
        obj = problem.objective_of(a)
        gap = (obj - bound) / max(abs(bound), 1e-12)
        info["gap"] = gap
        if gap <= self.params["opt_tol"] + 1e-12:
            return Outcome(a, "optimal", "repaired allocation meets the LP bound", bound, info)
        return Outcome(a, "feasible", f"LP relaxation repaired (gap {gap:.3%})", bound, info)
