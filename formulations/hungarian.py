"""``hungarian``: TA_P's allocation (eq. 8), exact min-cost assignment.

One-to-one problems are solved by :func:`scipy.optimize.linear_sum_assignment`, natively
rectangular by default or, with ``unbalanced="virtual"``, padded to a square matrix with the
paper's virtual agents at the maximum cost (both give the same assignment of the real agents).

Many-to-one problems are solved by replicating evader ``j`` into ``slots_j`` columns
(``spec/model.md`` 5.2):

1. ``need_j``: the fewest pursuers whose largest capabilities reach ``demand_j`` (eq. 14);
   ``m`` (and a flag in ``info``) where all of them cannot.
2. While ``sum(need) > m``: lower the largest ``need_j`` by one (ties: lowest index), never
   below 1.
3. While ``sum(need) < m`` and ``fill_spare``: give the spare pursuers as extra slots in
   proportion to demand (largest remainder, ties: lowest index), capped where an upper bound
   allows no more.

The slot assignment is optimal; team capacity is *not* guaranteed (the formulations that
guarantee it are ``lp``, ``milp`` and ``ecf_auction``): evaders left below their demand are
listed in ``info["uncovered"]``.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from allocopt.problem import AllocationProblem

from .base import Formulation, Option, Outcome

__all__ = ["Hungarian", "slot_counts"]


def _need(problem: AllocationProblem) -> tuple[np.ndarray, list[int]]:
    m, k = problem.shape
    capm = np.where(np.isfinite(problem.cost), problem.capability_matrix, 0.0)
    srt = -np.sort(-capm, axis=0)  # descending per column
    cum = np.cumsum(srt, axis=0)  # cum[r, j]: best r+1 pursuers
    reach = cum >= problem.demand[None, :] - 1e-9
    need = np.where(reach.any(axis=0), reach.argmax(axis=0) + 1, m)
    need = np.where(problem.demand <= 0, 0, need)
    short = [int(j) for j in np.flatnonzero(~reach[-1] & (problem.demand > 0))]
    return need.astype(int), short


def _max_slots(problem: AllocationProblem) -> np.ndarray:
    m, k = problem.shape
    if np.all(np.isinf(problem.upper)):
        return np.full(k, m)
    capm = np.where(np.isfinite(problem.cost), problem.capability_matrix, np.inf)
    asc = np.cumsum(np.sort(capm, axis=0), axis=0)
    fits = (asc <= problem.upper[None, :] + 1e-9).sum(axis=0)
    return np.where(np.isinf(problem.upper), m, fits).astype(int)


def slot_counts(problem: AllocationProblem, fill_spare: bool = True) -> tuple[np.ndarray, dict]:
    """Number of columns each evader gets in the slot-expanded assignment.

    Examples
    --------
    >>> p = AllocationProblem([[0.0, 0.0]] * 5, capability=[4, 4, 3, 2, 1], demand=[8, 3])
    >>> slot_counts(p)[0].tolist()
    [3, 2]
    """
    m, k = problem.shape
    need, short = _need(problem)
    cap_slots = _max_slots(problem)
    need = np.minimum(need, np.maximum(cap_slots, 0))
    while need.sum() > m and need.max() > 1:
        need[int(np.argmax(need))] -= 1
    spare = m - int(need.sum())
    if fill_spare and spare > 0:
        room = cap_slots - need
        weights = np.where(room > 0, problem.demand, 0.0)
        if weights.sum() <= 0:
            weights = (room > 0).astype(float)
        if weights.sum() > 0:
            extra = np.zeros(k, dtype=int)
            while spare > 0 and (room - extra > 0).any():
                w = np.where(room - extra > 0, weights, 0.0)
                if w.sum() <= 0:
                    w = (room - extra > 0).astype(float)
                quota = spare * w / w.sum()
                give = np.minimum(np.floor(quota).astype(int), room - extra)
                left = spare - int(give.sum())
                if left > 0:
                    rem = np.where(room - extra - give > 0, quota - np.floor(quota), -1.0)
                    order = np.lexsort((np.arange(k), -rem))
                    for j in order[:left]:
                        if rem[j] >= 0:
                            give[j] += 1
                if give.sum() == 0:
                    break
                extra += give
                spare -= int(give.sum())
            need = need + extra
    return need, {"short_of_demand": short}


class Hungarian(Formulation):
    """Exact min-cost assignment (scipy), many-to-one by evader slots.

    Options
    -------
    unbalanced : {"native", "virtual"}
        ``native`` solves rectangular matrices directly; ``virtual`` pads with the
        paper's virtual agents at the maximum cost.
    fill_spare : bool
        Give spare pursuers extra slots in proportion to demand (default True).

    Examples
    --------
    >>> import allocopt
    >>> allocopt.solve([[0.1736, 0.0], [0.8402, 1.0]], "hungarian").assignment.tolist()
    [1, 0]
    """

    name = "hungarian"
    summary = "Exact min-cost assignment with evader slots"
    guarantees_capacity = False
    capacity_teams = False
    options = (
        Option("unbalanced", "native", str, "how to treat m != k", choices=("native", "virtual")),
        Option("fill_spare", True, bool, "give spare pursuers extra slots"),
    )

    def _solve(self, problem: AllocationProblem) -> Outcome:
        m, k = problem.shape
        if problem.is_one_to_one:
            slots = np.ones(k, dtype=int)
            info: dict = {}
        else:
            slots, info = slot_counts(problem, self.params["fill_spare"])
        cols = np.repeat(np.arange(k), slots)
        info["slots"] = slots.tolist()
        if cols.size == 0:
            return Outcome(np.full(m, -1), "optimal", "no slots to fill", info=info)
        cost = problem.cost[:, cols]
        finite = np.isfinite(cost)
        big = (np.abs(cost[finite]).max() + 1.0) * (m + cols.size) if finite.any() else 1.0
        work = np.where(finite, cost, big)
        if self.params["unbalanced"] == "virtual" and work.shape[0] != work.shape[1]:
            n = max(work.shape)
            pad = np.full((n, n), work.max() if work.size else 0.0)
            pad[: work.shape[0], : work.shape[1]] = work
            rows, cidx = linear_sum_assignment(pad)
            keep = (rows < m) & (cidx < cols.size)
            rows, cidx = rows[keep], cidx[keep]
        else:
            rows, cidx = linear_sum_assignment(work)
        ok = finite[rows, cidx]
        assignment = np.full(m, -1, dtype=int)
        assignment[rows[ok]] = cols[cidx[ok]]
        # A slot problem that needs a forbidden pair to fill a slot: evaluate coverage.
        slot_need = min(m, cols.size)
        if ok.sum() < slot_need and problem.is_one_to_one and m >= k:
            uncovered = sorted(set(range(k)) - set(assignment[assignment >= 0].tolist()))
            why = "every pursuer that could take it is forbidden or used"
            reasons = {j: why for j in uncovered}
            if not (np.isfinite(problem.cost).any(axis=0)).all():
                for j in np.flatnonzero(~np.isfinite(problem.cost).any(axis=0)):
                    reasons[int(j)] = "every pair with this evader is forbidden"
            return self.infeasible_outcome(problem, reasons)
        if problem.assign_all and (assignment < 0).any():
            bad = np.flatnonzero(assignment < 0)
            return self.infeasible_outcome(
                problem, {-1: f"pursuers {bad.tolist()} cannot be assigned to an allowed evader"}
            )
        if problem.is_one_to_one:
            return Outcome(assignment, "optimal", "optimal assignment", info=info)
        reasons = problem.obvious_infeasibility()
        if reasons:
            # No allocation can meet the demands: say so, but keep the slot assignment as
            # the best effort TA_P chases with (the paper ignores capacity in section 5.1).
            out = self.infeasible_outcome(problem, reasons)
            out.assignment = assignment
            out.message += "; the slot assignment is returned as a best effort"
            out.info = {**info, **(out.info or {})}
            return out
        msg = "optimal for the slot-expanded assignment (team capacity not guaranteed)"
        return Outcome(assignment, "optimal", msg, info=info)
