"""Helpers shared by the sub-commands: JSON output, tables on stderr, number parsing."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import ConfigError
from ..problem import _jsonable

__all__ = [
    "add_json_flag",
    "check_min",
    "emit_json",
    "err",
    "format_matrix",
    "parse_pairs",
    "read_matrix",
]


def add_json_flag(parser) -> None:
    parser.add_argument("--json", action="store_true",
                        help="print exactly one JSON document on stdout (tables go to stderr)")


def emit_json(doc: Any) -> None:
    """Write one JSON document to stdout (NaN and infinity become null)."""
    json.dump(_jsonable(doc), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def err(*lines: str) -> None:
    """Human-readable output: always on stderr, so stdout stays machine-readable."""
    for line in lines:
        print(line, file=sys.stderr)


def format_matrix(a: Any, digits: int = 4, indent: str = "  ") -> str:
    """A matrix as aligned text rows."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    cells = [[f"{v:.{digits}f}" if np.isfinite(v) else str(v) for v in row] for row in a]
    width = max(len(c) for row in cells for c in row)
    return "\n".join(indent + " ".join(c.rjust(width) for c in row) for row in cells)


def read_matrix(path: str) -> np.ndarray:
    """Read a cost matrix from CSV (comma or whitespace separated, ``inf`` allowed) or .npy."""
    p = Path(path)
    if not p.exists():
        raise ConfigError(str(p), "file not found")
    if p.suffix == ".npy":
        try:
            arr = np.load(p, allow_pickle=False)
        except ValueError as exc:
            raise ConfigError(str(p), f"is not a readable .npy array: {exc}") from None
    else:
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise ConfigError(str(p), "is not a UTF-8 text CSV file") from None
        rows = []
        for lineno, line in enumerate(text.splitlines(), 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            tokens = [t for t in line.replace(",", " ").split() if t]
            try:
                rows.append([float(t) for t in tokens])
            except ValueError:
                bad = next(t for t in tokens if not _is_float(t))
                raise ConfigError(f"{p}: line {lineno}", "is not a number", bad) from None
        if not rows:
            raise ConfigError(str(p), "holds no numbers (empty cost matrix)")
        widths = {len(r) for r in rows}
        if len(widths) != 1:
            raise ConfigError(str(p), "rows must all have the same number of values",
                              sorted(widths))
        arr = np.array(rows)
    if arr.ndim != 2 or not np.issubdtype(arr.dtype, np.number):
        raise ConfigError(str(p), "must hold a 2-D numeric matrix", arr.shape)
    arr = arr.astype(float)
    if np.isnan(arr).any():
        i, j = np.argwhere(np.isnan(arr))[0]
        raise ConfigError(f"{p}: [{i}, {j}]", "cost must not be NaN (use inf to forbid a pair)",
                          "nan")
    return arr


def _is_float(t: str) -> bool:
    try:
        float(t)
    except ValueError:
        return False
    return True


def parse_pairs(flag: str, pairs: list[str]) -> dict[str, Any]:
    """``["dt=0.05", "repulsion=all"]`` -> ``{"dt": 0.05, "repulsion": "all"}`` (YAML scalars).

    Examples
    --------
    >>> parse_pairs("--set", ["dt=0.05", "repulsion=all", "object_stimuli=true"])
    {'dt': 0.05, 'repulsion': 'all', 'object_stimuli': True}
    """
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(flag, "must be KEY=VALUE", pair)
        try:
            value = yaml.safe_load(text) if text.strip() else None
        except yaml.YAMLError:
            value = text
        if isinstance(value, (dict, list)):
            raise ConfigError(f"{flag} {key}", "must be a single value", text)
        out[key] = value
    return out


def check_min(**flags: tuple[int | None, int]) -> None:
    """Reject integer flags below their minimum: ``check_min(workers=(args.workers, 1))``.

    A value of None (flag not given) passes. Raises ConfigError naming ``--flag``.

    Examples
    --------
    >>> check_min(workers=(2, 1), trials=(None, 1))
    >>> check_min(workers=(0, 1))
    Traceback (most recent call last):
    ...
    allocopt.errors.ConfigError: --workers: must be >= 1 (got 0)
    """
    for name, (value, low) in flags.items():
        if value is not None and value < low:
            raise ConfigError(f"--{name.replace('_', '-')}", f"must be >= {low}", value)
