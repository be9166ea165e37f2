"""One table of formulations, with lazy imports.

Importing :mod:`allocopt` imports no solver: a formulation's module (and with it cvxpy,
networkx, ...) is imported the first time the formulation is asked for.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

from .errors import ConfigError, did_you_mean

__all__ = ["FORMULATIONS", "get_class", "list_formulations", "make", "solve"]

#: name -> (entry point "module:Class", required modules, one-line summary)
FORMULATIONS: dict[str, tuple[str, tuple[str, ...], str]] = {
    "hungarian": (
        "formulations.hungarian:Hungarian",
        ("scipy",),
        "TA_P's allocation: exact min-cost assignment (scipy), many-to-one by evader slots",
    ),
    "lp": (
        "formulations.lp:LPRelaxation",
        ("cvxpy", "clarabel"),
        "LP relaxation of the coalition problem (cvxpy + Clarabel), repaired to an integer team",
    ),
    "milp": (
        "formulations.milp:MILP",
        ("scipy",),
        "Exact coalition integer program (HiGHS), with a time limit",
    ),
    "flow": (
        "formulations.flow:MinCostFlow",
        ("networkx",),
        "Team-size quotas as min-cost flow (networkx network simplex)",
    ),
    "greedy": (
        "formulations.greedy:Greedy",
        (),
        "Rational instantaneous greedy auction: cheapest free pair first",
    ),
    "ecf_auction": (
        "formulations.ecf_auction:ECFAuction",
        (),
        "TA_ECF baseline (reconstruction): ECF-threshold leader and collaborator auction",
    ),
}


def _check_name(name: str) -> str:
    if name not in FORMULATIONS:
        raise ConfigError(
            "formulation", f"unknown formulation '{name}'. {did_you_mean(name, FORMULATIONS)}"
        )
    return name


def get_class(name: str) -> type:
    """The formulation class registered as ``name`` (imports its module)."""
    entry, requires, _ = FORMULATIONS[_check_name(name)]
    missing = [r for r in requires if importlib.util.find_spec(r) is None]
    if missing:
        raise ConfigError(
            "formulation", f"'{name}' needs the missing package(s) {', '.join(missing)}", name
        )
    module, _, cls = entry.partition(":")
    return getattr(importlib.import_module(module), cls)


def list_formulations() -> list[dict[str, Any]]:
    """Every registered formulation: name, whether it can run here, and a summary.

    Examples
    --------
    >>> names = [f["name"] for f in list_formulations()]
    >>> "hungarian" in names
    True
    """
    out = []
    for name, (entry, requires, summary) in FORMULATIONS.items():
        module = entry.partition(":")[0]
        ok = all(importlib.util.find_spec(r) is not None for r in requires)
        ok = ok and importlib.util.find_spec(module) is not None
        out.append({"name": name, "available": ok, "summary": summary})
    return out


def make(name: str, **options: Any):
    """A formulation instance with validated options.

    An instance keeps whatever it compiles (cvxpy programs, ...) between calls on
    problems of the same shape, which is what a re-allocating simulator wants.

    Examples
    --------
    >>> f = make("hungarian")
    >>> f.solve([[1.0, 2.0], [2.0, 1.0]]).assignment.tolist()
    [0, 1]
    """
    return get_class(name)(**options)


def solve(problem_or_cost: Any, formulation: str = "hungarian", **options: Any):
    """Solve an allocation problem (or a raw cost matrix, one-to-one) with one formulation.

    Examples
    --------
    >>> solve([[4.0, 1.0], [2.0, 3.0]]).objective
    3.0
    """
    return make(formulation, **options).solve(problem_or_cost)
