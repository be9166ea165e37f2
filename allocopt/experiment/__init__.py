"""Experiments: many trials of several formulations with common random numbers.

:func:`run_experiment` reads an experiment file (``spec/interfaces.md``), validates it
completely, runs every (trial, label) pair on a local process pool or Dask, writes one
JSON Lines row per run as it goes, and returns an :class:`ExperimentResult` with
per-label statistics and paired comparisons. See ``docs/experiments.md``.

Importing this package imports neither dask nor tqdm (they are imported when used).
"""

from __future__ import annotations

from .config import ExperimentConfig, FormulationSpec, load_experiment, trial_seeds
from .results import read_rows
from .runner import ExperimentResult, run_experiment, run_trial, scenario_hash
from .stats import describe, paired_comparison, paired_comparisons, summarize

__all__ = [
    "ExperimentConfig",
    "ExperimentResult",
    "FormulationSpec",
    "describe",
    "load_experiment",
    "paired_comparison",
    "paired_comparisons",
    "read_rows",
    "run_experiment",
    "run_trial",
    "scenario_hash",
    "summarize",
    "trial_seeds",
]
