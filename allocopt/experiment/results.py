"""Results files of an experiment directory.

``out/results.jsonl``
    One JSON object per line and per (trial, label), appended and flushed as each run
    finishes, so an interrupted sweep keeps every finished row (a half-written last line
    is ignored on resume).
``out/experiment.json``
    The normalised configuration and its ``config_hash``; ``resume`` refuses a directory
    written by another configuration.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..problem import _jsonable

__all__ = ["RESULTS_NAME", "META_NAME", "ResultsWriter", "read_rows", "read_meta",
           "write_meta"]

RESULTS_NAME = "results.jsonl"
META_NAME = "experiment.json"

#: Keys of every row, in the order they are written.
ROW_KEYS = ("trial", "label", "formulation", "status", "total_time", "sum_capture_times",
            "captured", "reallocations", "switches", "n_pursuers", "n_evaders",
            "scenario_hash", "seed", "scenario_seed", "wall_time_s", "error")


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """The complete rows of a JSON Lines results file (an unfinished last line is skipped).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "r.jsonl"
    >>> _ = p.write_text('{"trial": 0, "label": "a"}\\n{"trial": 1, "lab')
    >>> read_rows(p)
    [{'trial': 0, 'label': 'a'}]
    """
    path = Path(path)
    if not path.exists():
        return []
    rows = []
    lines = path.read_text(encoding="utf-8").split("\n")
    for lineno, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            if lineno == len(lines):  # the last line of an interrupted write
                continue
            raise ConfigError(f"{path}: line {lineno}", "is not a JSON object (corrupt "
                              "results file)", line[:60]) from None
        if not isinstance(row, dict) or "trial" not in row or "label" not in row:
            raise ConfigError(f"{path}: line {lineno}", "is not a result row with trial and "
                              "label", line[:60])
        rows.append(row)
    return rows


def read_meta(out: str | Path) -> dict[str, Any] | None:
    """``out/experiment.json`` as a dict, or None when absent."""
    path = Path(out) / META_NAME
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError:
        raise ConfigError(str(path), "is not valid JSON (corrupt experiment directory)") from None


def write_meta(out: str | Path, meta: Mapping[str, Any]) -> Path:
    """Write ``out/experiment.json`` atomically."""
    path = Path(out) / META_NAME
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(_jsonable(dict(meta)), indent=2, allow_nan=False) + "\n",
                   encoding="utf-8")
    os.replace(tmp, path)
    return path


class ResultsWriter:
    """Append rows to a JSON Lines file, flushing (and fsync-ing) after every row.

    Parameters
    ----------
    path : path
    append : bool
        Keep existing rows (resume); otherwise the file is truncated.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "r.jsonl"
    >>> with ResultsWriter(p) as w:
    ...     w.write({"trial": 0, "label": "a", "total_time": float("nan")})
    >>> read_rows(p)
    [{'trial': 0, 'label': 'a', 'total_time': None}]
    """

    def __init__(self, path: str | Path, append: bool = False):
        self.path = Path(path)
        if append and self.path.exists():
            _drop_partial_last_line(self.path)
        self._fh = self.path.open("a" if append else "w", encoding="utf-8")

    def write(self, row: Mapping[str, Any]) -> None:
        ordered = {k: row[k] for k in ROW_KEYS if k in row}
        ordered.update({k: v for k, v in row.items() if k not in ordered})
        self._fh.write(json.dumps(_jsonable(ordered), allow_nan=False) + "\n")
        self._fh.flush()
        try:
            os.fsync(self._fh.fileno())
        except OSError:  # pragma: no cover - e.g. a pipe
            pass

    def write_all(self, rows: Iterable[Mapping[str, Any]]) -> None:
        for row in rows:
            self.write(row)

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _drop_partial_last_line(path: Path) -> None:
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        cut = data.rfind(b"\n") + 1
        with path.open("r+b") as fh:
            fh.truncate(cut)
