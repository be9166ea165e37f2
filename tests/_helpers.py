"""Shared helpers of the formulation tests (not collected: no ``test_`` prefix)."""

from __future__ import annotations

import itertools

import numpy as np

from allocopt.problem import AllocationProblem

from .helpers import ORLIB

__all__ = ["ORLIB", "brute_force"]


def brute_force(problem: AllocationProblem) -> float:
    """Exact optimum by enumerating every assignment (tiny problems only); inf if infeasible."""
    m, k = problem.shape
    grid = np.array(list(itertools.product(range(-1, k), repeat=m)))
    best = np.inf
    for a in grid:
        if problem.is_feasible(a):
            best = min(best, problem.objective_of(a))
    return best
