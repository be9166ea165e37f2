"""Numbers the paper publishes, kept only as *targets and references*.

They are never returned as results: every figure the project reports is computed by its
own code and printed beside these.
"""

from __future__ import annotations

#: Section 5.1, Table 2 example: the emotional cost and the allocation.
TABLE2 = {
    "C_R": [[0.0, 0.0], [0.0, 0.0]],
    "C_E": [[0.1736, 0.0], [0.8402, 1.0]],
    "T": [[0, 1], [1, 0]],
}

#: Section 5.3, Table 3: mean and variance of the pursuit time over 50 runs.
TABLE3 = {
    "TA_P": {"mean": 34.98, "variance": 156.495},
    "TA_ECF": {"mean": 36.92, "variance": 305.155},
    "claimed": {"mean_improvement_pct": 5.6, "variance_reduction_pct": 46.02},
}
