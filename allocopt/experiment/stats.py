"""Statistics of an experiment: per-label summaries and paired comparisons (scipy).

Censored runs (``truncated``: ``t_max`` reached before every capture) have no pursuit time;
they are excluded from every time statistic and counted in ``censored``, never counted as a
time. Runs that failed (status ``error``) are excluded too and counted in ``errors``.

Conventions
-----------
- ``variance`` is the **sample** variance (``ddof=1``), ``std`` its square root.
- ``ci95`` of a mean is the two-sided Student-t interval
  ``mean +- t(0.975, n-1) * std / sqrt(n)``; None when ``n < 2``.
- Paired comparisons use the trials where **both** labels terminated; ``mean_diff`` is the
  mean of ``a - b`` (negative: ``a`` is faster), ``ci95`` its t-interval, and ``p_value`` the
  two-sided Wilcoxon signed-rank test (``scipy.stats.wilcoxon(a, b)``, scipy's defaults:
  zero differences dropped). When every difference is zero the p-value is 1.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["describe", "paired_comparison", "paired_comparisons", "summarize", "t_interval"]


def t_interval(values: Sequence[float] | np.ndarray, level: float = 0.95
               ) -> list[float] | None:
    """Student-t confidence interval ``[lo, hi]`` of the mean; None when ``n < 2``.

    Examples
    --------
    >>> [round(v, 4) for v in t_interval([1.0, 2.0, 3.0])]  # 2 -+ 4.3027 / sqrt(3)
    [-0.4841, 4.4841]
    """
    from scipy import stats

    x = np.asarray(values, dtype=float)
    n = x.size
    if n < 2:
        return None
    mean = float(x.mean())
    half = float(stats.t.ppf(0.5 + level / 2, n - 1) * x.std(ddof=1) / math.sqrt(n))
    return [mean - half, mean + half]


def describe(values: Sequence[float] | np.ndarray, censored: int = 0, errors: int = 0
             ) -> dict[str, Any]:
    """Summary of the pursuit times of one label.

    Parameters
    ----------
    values : sequence of float
        Times of the runs that terminated (censored runs must not be in it).
    censored : int
        Number of truncated runs (reported, not used).
    errors : int
        Number of failed runs (reported, not used).

    Returns
    -------
    dict
        ``n, mean, variance (ddof=1), std, median, min, max (the worst case), ci95,
        censored, errors, runs``. Statistics that need more values are None.

    Examples
    --------
    >>> d = describe([30.0, 40.0, 50.0], censored=1)
    >>> d["n"], d["mean"], d["variance"], d["median"], d["max"], d["censored"], d["runs"]
    (3, 40.0, 100.0, 40.0, 50.0, 1, 4)
    """
    x = np.asarray(list(values), dtype=float)
    n = int(x.size)
    out: dict[str, Any] = {"n": n, "mean": None, "variance": None, "std": None,
                           "median": None, "min": None, "max": None, "ci95": None,
                           "censored": int(censored), "errors": int(errors),
                           "runs": n + int(censored) + int(errors)}
    if n:
        out.update(mean=float(x.mean()), median=float(np.median(x)), min=float(x.min()),
                   max=float(x.max()))
    if n >= 2:
        var = float(x.var(ddof=1))
        out.update(variance=var, std=math.sqrt(var), ci95=t_interval(x))
    return out


def _value(row: Mapping[str, Any], metric: str) -> float | None:
    if row.get("status") != "terminated":
        return None
    v = row.get(metric)
    return None if v is None else float(v)


def summarize(rows: Iterable[Mapping[str, Any]], labels: Sequence[str] | None = None,
              metric: str = "total_time") -> dict[str, dict[str, Any]]:
    """Per-label :func:`describe` of the result rows (one row per trial and label).

    Examples
    --------
    >>> rows = [{"label": "a", "status": "terminated", "total_time": 10.0},
    ...         {"label": "a", "status": "truncated", "total_time": None},
    ...         {"label": "a", "status": "terminated", "total_time": 20.0}]
    >>> s = summarize(rows)["a"]
    >>> s["n"], s["mean"], s["censored"]
    (2, 15.0, 1)
    """
    rows = list(rows)
    if labels is None:
        labels = list(dict.fromkeys(r["label"] for r in rows))
    out = {}
    for label in labels:
        mine = [r for r in rows if r["label"] == label]
        values = [v for r in mine if (v := _value(r, metric)) is not None]
        censored = sum(r.get("status") == "truncated" for r in mine)
        errors = sum(r.get("status") not in ("terminated", "truncated") for r in mine)
        out[label] = describe(values, censored=censored, errors=errors)
    return out


def paired_comparison(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray
                      ) -> dict[str, Any]:
    """Paired comparison of two equally long samples (trial ``i`` of ``a`` with that of ``b``).

    Returns ``test`` ("wilcoxon"), ``n``, ``p_value`` (two-sided Wilcoxon signed-rank),
    ``statistic``, ``mean_diff`` (mean of a - b) and ``ci95`` of the mean difference.

    Examples
    --------
    >>> r = paired_comparison([1.0, 2.0, 3.0, 4.0], [2.0, 2.5, 4.5, 4.5])
    >>> r["n"], r["mean_diff"], round(r["p_value"], 3)
    (4, -0.875, 0.125)
    """
    from scipy import stats

    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples must have the same length ({a.size} != {b.size})")
    d = a - b
    n = int(d.size)
    out: dict[str, Any] = {"test": "wilcoxon", "n": n, "p_value": None, "statistic": None,
                           "mean_diff": float(d.mean()) if n else None,
                           "ci95": t_interval(d)}
    if n and np.all(d == 0):
        out.update(p_value=1.0, statistic=0.0, note="every paired difference is zero")
    elif n:
        res = stats.wilcoxon(a, b)
        out.update(p_value=float(res.pvalue), statistic=float(res.statistic))
    return out


def paired_comparisons(rows: Iterable[Mapping[str, Any]], labels: Sequence[str],
                       metric: str = "total_time",
                       pairs: Sequence[tuple[str, str]] | None = None) -> list[dict[str, Any]]:
    """:func:`paired_comparison` for every pair of labels (file order: ``a`` before ``b``),
    over the trials where both terminated.

    Examples
    --------
    >>> rows = [{"trial": t, "label": lab, "status": "terminated", "total_time": v}
    ...         for t, (x, y) in enumerate([(1, 2), (2, 2.5), (3, 4.5), (4, 4.5)])
    ...         for lab, v in (("a", x), ("b", y))]
    >>> p = paired_comparisons(rows, ["a", "b"])[0]
    >>> p["a"], p["b"], p["n"], p["mean_diff"]
    ('a', 'b', 4, -0.875)
    """
    by: dict[str, dict[int, float]] = {label: {} for label in labels}
    for r in rows:
        if r["label"] in by and (v := _value(r, metric)) is not None:
            by[r["label"]][int(r["trial"])] = v
    if pairs is None:
        pairs = list(itertools.combinations(labels, 2))
    out = []
    for a, b in pairs:
        common = sorted(set(by[a]) & set(by[b]))
        res = paired_comparison([by[a][t] for t in common], [by[b][t] for t in common])
        out.append({"a": a, "b": b, **res})
    return out
