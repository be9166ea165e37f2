"""``allocopt reproduce``: the paper's experiments, side by side with the paper."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..calibrate import calibrate, table2_scenario
from ..cost import cost_matrices
from ..paper import TABLE2
from ..registry import solve
from .common import add_json_flag, emit_json, err, format_matrix

EXPERIMENTS = ("table2",)


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce", help="reproduce the paper's experiments beside the paper's numbers",
        description="Reproduce an experiment of the paper and print our numbers beside the "
        "paper's. table2: the section 5.1 example (C_E and the allocation T) with the "
        "default and the fitted table2 presets, and the calibration that fits table2.")
    p.add_argument("experiment", choices=EXPERIMENTS, help="which experiment")
    add_json_flag(p)
    p.set_defaults(func=run)


def allocation_matrix(assignment: np.ndarray, k: int) -> list[list[int]]:
    T = np.zeros((assignment.size, k), dtype=int)
    rows = np.flatnonzero(assignment >= 0)
    T[rows, assignment[rows]] = 1
    return T.tolist()


def reproduce_table2() -> dict[str, Any]:
    """Compute the Table 2 reproduction document (``spec/interfaces.md``)."""
    presets = {}
    for preset in ("default", "table2"):
        s = table2_scenario(preset)
        c = cost_matrices(s)
        alloc = solve(c.cost, "hungarian")
        ce = c.C_E
        presets[preset] = {
            "C_R": c.C_R.tolist(), "C_E": ce.tolist(), "cost": c.cost.tolist(),
            "T": allocation_matrix(alloc.assignment, s.k),
            "parameters": {p: getattr(s.emotion_model, p) for p in ("beta", "rho", "kappa")},
            "max_abs_diff_C_E": float(np.abs(ce - np.array(TABLE2["C_E"])).max()),
            "ordering_matches": bool(ce[0, 1] < ce[0, 0] < ce[1, 0] < ce[1, 1]),
            "T_matches": allocation_matrix(alloc.assignment, s.k) == TABLE2["T"],
        }
    fit = calibrate(TABLE2["C_E"], table2_scenario("default"), ("kappa", "rho"))
    return {
        "paper": {"C_E": TABLE2["C_E"], "T": TABLE2["T"], "C_R": TABLE2["C_R"]},
        "presets": presets,
        "calibration": {
            "parameters": fit.parameters, "start": fit.start, "residual": fit.residual,
            "rms": fit.rms, "success": fit.success,
            "note": "two-parameter fit (kappa, rho) to a min-max normalised 2x2 target with "
                    "one entry 0 and one 1: only two numbers are free, so an exact match is "
                    "no proof of recovering the authors' model",
        },
    }


def run(args) -> int:
    doc = reproduce_table2()
    if args.json:
        emit_json(doc)
    err("Table 2 example (paper section 5.1): 2 pursuers x 2 evaders, event stimuli only, "
        "w_pursuit = w_emotion = 1, w_distance = w_wage = 0.5, capacity ignored")
    err("paper C_E:", format_matrix(doc["paper"]["C_E"]),
        f"paper T: {doc['paper']['T']}")
    for name, r in doc["presets"].items():
        params = ", ".join(f"{k}={v:.4f}" for k, v in r["parameters"].items())
        err(f"\npreset '{name}' ({params}):", "our C_E:", format_matrix(r["C_E"]),
            f"our T: {r['T']}   T matches paper: {r['T_matches']}   ordering "
            f"C_E[0,1] < C_E[0,0] < C_E[1,0] < C_E[1,1]: {r['ordering_matches']}   "
            f"max |C_E - paper| = {r['max_abs_diff_C_E']:.2e}")
    cal = doc["calibration"]
    fitted = ", ".join(f"{k}={v:.4f}" for k, v in cal["parameters"].items())
    start = ", ".join(f"{k}={v:g}" for k, v in cal["start"].items())
    err(f"\ncalibration from the default preset ({start}) -> {fitted}; "
        f"residual max|C_E - paper| = {cal['residual']:.2e}",
        "NOTE: the exact match of preset 'table2' is a two-parameter fit; min-max "
        "normalisation leaves only two free numbers in this 2 x 2 target, so it does not "
        "prove that we recovered the authors' (undefined) HMM model.")
    return 0
