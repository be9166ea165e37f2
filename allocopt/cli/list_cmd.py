"""``allocopt list``: the registered formulations."""

from __future__ import annotations

from ..errors import ConfigError
from ..registry import get_class, list_formulations
from .common import add_json_flag, emit_json, err


def register(sub) -> None:
    p = sub.add_parser("list", help="list the allocation formulations and their options",
                       description="List every registered formulation: whether it can run "
                       "here, a one-line summary, and its options with defaults.")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    rows = list_formulations()
    for row in rows:
        row["options"] = []
        if row["available"]:
            try:
                cls = get_class(row["name"])
            except (ConfigError, ImportError) as exc:
                row["available"] = False
                row["unavailable_because"] = str(exc)
                continue
            row["options"] = [{"name": o.name, "default": o.default, "doc": o.doc}
                              for o in cls.options]
            row["guarantees_capacity"] = bool(cls.guarantees_capacity)
    if args.json:
        emit_json(rows)
        return 0
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        mark = "" if r["available"] else "  [not available here]"
        err(f"{r['name'].ljust(width)}  {r['summary']}{mark}")
        for o in r["options"]:
            err(f"{'':{width}}    --option {o['name']}={o['default']!r}: {o['doc']}")
    return 0
