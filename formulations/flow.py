"""``flow``: team-size quotas as a min-cost flow (``spec/model.md`` 5.4).

Each evader ``j`` needs at least ``q_j`` pursuers and at most ``U_j``:

* ``q_j`` = the smallest number of its allowed pursuers whose *largest* capabilities reach
  ``demand_j`` (the ``need_j`` of :func:`formulations.hungarian.slot_counts`, step 1);
* ``U_j`` = the largest number of its allowed pursuers whose *smallest* capabilities fit
  under ``upper_j`` (``m`` without an upper bound).

Network: each pursuer supplies one unit; arcs pursuer -> evader (capacity 1, cost
``cost_ij``) for the allowed pairs; evader -> sink with the lower bound ``q_j`` (as node
demand) and capacity ``U_j - q_j``; pursuer -> sink ("idle", cost 0) unless ``assign_all``.
With ``fill_spare`` the idle arcs carry a penalty larger than any allocation's cost, so spare
pursuers join the evaders with room (cheapest placement). Shortfall arcs at a prohibitive
cost keep the network feasible, so an infeasible instance is diagnosed (the evaders whose
quota had to be filled by shortfall are named) instead of raising.

Exactness: when every evader's capability is *uniform* (all its allowed pursuers
contribute the same amount), "team capability in [demand, upper]" is exactly "team size in
[q_j, U_j]", and with ``fill_spare=False`` the flow is the exact optimum of the coalition
problem (status ``optimal``). Otherwise a team of ``q_j`` pursuers may fall short of the
demand (or exceed the upper bound): ``guarantees_capacity`` is False, the status is
``feasible`` and the message and ``info["uncovered"]`` name such evaders.

Precision: networkx's network simplex needs integer costs. Costs are multiplied by
``scale`` and rounded; by default (``scale=None``) ``scale = 1`` when every cost is an
integer of magnitude below ``1e12``, else ``precision / max|cost|``. The allocation found is
optimal for the rounded costs, hence within ``m / (2 * scale)`` of the float optimum
(``info["rounding_bound"]``); ``info["scaled_objective"]`` (the rounded objective divided by
``scale``) is reported beside the float objective the base class recomputes from ``cost``.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from allocopt.problem import AllocationProblem

from .base import Formulation, Option, Outcome
from .hungarian import _max_slots, _need

__all__ = ["MinCostFlow", "quotas"]


def quotas(problem: AllocationProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q, U, uniform)``: team-size bounds per evader and whether its capability is uniform.

    Examples
    --------
    >>> p = AllocationProblem(np.ones((5, 2)), capability=[2, 2, 2, 2, 2], demand=[3, 2],
    ...                       upper=[4, 10])
    >>> [v.tolist() for v in quotas(p)]
    [[2, 1], [2, 5], [True, True]]
    """
    m, k = problem.shape
    fin = np.isfinite(problem.cost)
    capm = problem.capability_matrix
    q, _ = _need(problem)
    U = np.minimum(_max_slots(problem), fin.sum(axis=0))
    hi = np.where(fin, capm, -np.inf).max(axis=0)
    lo = np.where(fin, capm, np.inf).min(axis=0)
    uniform = ~fin.any(axis=0) | (hi - lo <= 1e-12)
    return q.astype(int), U.astype(int), uniform


class MinCostFlow(Formulation):
    """Team-size quotas by min-cost flow (networkx network simplex).

    Options
    -------
    fill_spare : bool, default False
        Spare pursuers join evaders with room (cheapest placement) instead of idling.
    scale : float or None, default None
        Cost multiplier before rounding to integers; None: automatic (see module docs).
    precision : float, default 1e9
        The automatic scale is ``precision / max|cost|`` for non-integer costs.

    Examples
    --------
    >>> import allocopt
    >>> p = allocopt.AllocationProblem([[1.0, 5.0], [2.0, 1.5], [3.0, 3.0], [4.0, 2.0]],
    ...                                demand=[2, 1])
    >>> a = allocopt.solve(p, "flow")
    >>> a.status, a.assignment.tolist(), a.objective
    ('optimal', [0, 0, -1, 1], 5.0)
    """

    name = "flow"
    summary = "Team-size quotas as min-cost flow (network simplex)"
    guarantees_capacity = False
    capacity_teams = False
    options = (
        Option("fill_spare", False, bool, "spare pursuers join evaders with room"),
        Option(
            "scale",
            None,
            float,
            "cost multiplier before rounding",
            low=0,
            low_open=True,
            none_ok=True,
        ),
        Option("precision", 1e9, float, "automatic scale numerator", low=1.0),
    )

    def _scale(self, cost: np.ndarray) -> float:
        if self.params["scale"] is not None:
            return float(self.params["scale"])
        top = float(np.abs(cost).max(initial=0.0))
        if top == 0:
            return 1.0
        if np.all(cost == np.round(cost)) and top < 1e12:
            return 1.0
        return self.params["precision"] / top

    def _solve(self, problem: AllocationProblem) -> Outcome:
        m, k = problem.shape
        reasons = problem.obvious_infeasibility()
        if reasons:
            return self.infeasible_outcome(problem, reasons)
        fin = np.isfinite(problem.cost)
        q, U, uniform = quotas(problem)
        U = np.maximum(U, q)
        rows, cols = np.nonzero(fin)
        scale = self._scale(problem.cost[fin])
        w = np.rint(problem.cost[rows, cols] * scale).astype(np.int64)
        span = int(np.abs(w).max(initial=0)) * (m + 1) + 1
        fill_pen = span if self.params["fill_spare"] else 0
        short_pen = span * (m + 2) * 4
        G = nx.DiGraph()
        for i in range(m):
            G.add_node(("p", i), demand=-1)
        for j in range(k):
            G.add_node(("e", j), demand=int(q[j]))
        G.add_node("short", demand=-int(q.sum()))
        G.add_node("sink", demand=m)
        G.add_edges_from(
            (("p", i), ("e", j), {"capacity": 1, "weight": int(c)})
            for i, j, c in zip(rows.tolist(), cols.tolist(), w.tolist(), strict=True)
        )
        G.add_edges_from(
            (("e", j), "sink", {"capacity": int(U[j] - q[j]), "weight": 0}) for j in range(k)
        )
        G.add_edges_from(
            ("short", ("e", j), {"capacity": int(q[j]), "weight": short_pen}) for j in range(k)
        )
        G.add_edge("short", "sink", capacity=int(q.sum()), weight=0)
        idle = short_pen if problem.assign_all else fill_pen
        # idle pursuers go through one node so the graph stays a DiGraph without parallel arcs
        G.add_node("idle", demand=0)
        G.add_edges_from((("p", i), "idle", {"capacity": 1, "weight": idle}) for i in range(m))
        G.add_edge("idle", "sink", capacity=m, weight=0)
        _, flow = nx.network_simplex(G)
        short = [j for j in range(k) if flow["short"].get(("e", j), 0) > 0]
        assignment = np.full(m, -1, dtype=int)
        for i in range(m):
            for node, f in flow[("p", i)].items():
                if f > 0 and node != "idle":
                    assignment[i] = node[1]
        unplaced = [i for i in range(m) if flow[("p", i)].get("idle", 0) > 0]
        if short or (problem.assign_all and unplaced):
            why = {j: f"its quota of {q[j]} pursuer(s) cannot be filled" for j in short}
            if problem.assign_all and unplaced:
                why[-1] = f"pursuers {unplaced} fit in no team (assign_all)"
            return self.infeasible_outcome(problem, why)
        rw = np.rint(problem.cost * scale)
        on = np.flatnonzero(assignment >= 0)
        info = {
            "quota": q.tolist(),
            "max_team": U.tolist(),
            "uniform_capability": bool(uniform.all()),
            "scale": scale,
            "scaled_objective": float(rw[on, assignment[on]].sum() / scale),
            "rounding_bound": m / (2 * scale),
        }
        bad = problem.violations(assignment)
        if bad:
            info["violations"] = bad
            return Outcome(
                assignment,
                "feasible",
                "quotas filled but capability is not uniform: " + "; ".join(bad),
                info=info,
            )
        if uniform.all() and not self.params["fill_spare"]:
            return Outcome(assignment, "optimal", "exact: uniform capabilities", info=info)
        msg = "quotas filled" + (" (spare pursuers placed)" if self.params["fill_spare"] else "")
        if not uniform.all():
            msg += "; capability not uniform, so optimal for the quotas only"
        return Outcome(assignment, "feasible", msg, info=info)
