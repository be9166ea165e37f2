"""The measured sentences of the docs pages, computed from the files benchmarks/ writes.

``docs_numbers.py`` renders the measured tables; this module renders the prose around them
that states measured numbers (the advice of docs/benchmarks.md, the readings of
docs/reproduction.md, the speed figures of docs/simulator.md and docs/model.md). Every
number comes from a results file, and every word that depends on a number ("faster",
"met", "every") is computed from it, so the sentence stays true when the file changes::

    ```python exec="on"
    from docs_prose import alloc_advice  # markdown-exec: hide
    print(alloc_advice())
    ```

Each function takes the documents it reads as optional arguments (the committed files by
default), so that ``tests/test_docs_numbers.py`` can check its words on made-up numbers.
"""

from __future__ import annotations

import re
from typing import Any

from docs_numbers import load, ms, pct_small, secs

# --------------------------------------------------------------------------- benchmarks.md
#: the label of a formulation in the benchmark files -> the formulation (the YAML files)
ALIASES = {"TA_P": "hungarian", "TA_ECF": "ecf_auction", "milp_30s": "milp"}
ALLOC = ("alloc_paper", "alloc_coalition", "alloc_coalition_large", "alloc_orlib")


def _groups(d: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """group -> label -> summary (the whole file as one group when it has no groups)."""
    return d.get("groups") or {"all": d["summary"]}


def _by_name(summary: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {ALIASES.get(label, label): s for label, s in summary.items()}


def _pool(summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """One summary of several groups: counts summed, the mean gap weighted by the answers."""
    gaps = [(s["feasible"], s["gap_mean"]) for s in summaries if s.get("gap_mean") is not None]
    weight = sum(f for f, _ in gaps)
    maxes = [s["gap_max"] for s in summaries if s.get("gap_max") is not None]
    return {"instances": sum(s["instances"] for s in summaries),
            "feasible": sum(s["feasible"] for s in summaries),
            "solved": sum(s["solved"] for s in summaries),
            "gap_mean": sum(f * g for f, g in gaps) / weight if weight else None,
            "gap_max": max(maxes) if maxes else None,
            "bounds_invalid": sum(s.get("bounds_invalid") or 0 for s in summaries)
            if any("bounds_invalid" in s for s in summaries) else None}


def _size(group: str) -> tuple[int, int]:
    m = re.search(r"(\d+)\s*x\s*(\d+)", group)
    return (int(m[1]), int(m[2])) if m else (0, 0)


def _pcts(values: list[float]) -> str:
    """``43-67 %``: the range of relative values, in whole percents."""
    lo, hi = round(100 * min(values)), round(100 * max(values))
    return f"{lo} %" if lo == hi else f"{lo}-{hi} %"


def _pcts_small(values: list[float]) -> str:
    lo, hi = pct_small(min(values)), pct_small(max(values))
    return lo if lo == hi else f"{lo[:-2]}-{hi}"


def _as_fast(a: float, b: float) -> str:
    """How time ``a`` compares with time ``b``: within 25 % is "as fast as"."""
    r = a / b
    return "as fast as" if 0.8 <= r <= 1.25 else "faster than" if r < 1 else "slower than"


def _on(k: int, n: int, what: str) -> str:
    return f"on every {what}" if k == n else f"on {k} of the {n} {what}s"


def _advice_paper(d: dict[str, Any]) -> str:
    s = _by_name(next(iter(_groups(d).values())))
    milp, lp, n = s["milp"], s["lp"], s["milp"]["instances"]
    proves = "proves every optimum" if milp["solved"] == n else \
        f"proves {milp['solved']} of the {n} optima"
    use = "milp" if milp["solved"] == n else "lp"
    capped = [(k, s[k]) for k in ("hungarian", "ecf_auction") if k in s]
    feasible = " and ".join(str(x["feasible"]) for _, x in capped)
    only = "only " if any(x["feasible"] < n for _, x in capped) else ""
    gaps = [x["gap_mean"] for _, x in capped if x["gap_mean"] is not None]
    cost = "" if not gaps else f", and where they do they cost {_pcts(gaps)} more than the " \
        "optimum on average"
    greedy = "" if "greedy" not in s else \
        f"; the greedy auction is feasible on {s['greedy']['feasible']}"
    return (f"- **At the paper's size (10 x 5), use `{use}`**: `milp` {proves} in "
            f"{ms(milp['time_sgm_s'])}, {_as_fast(milp['time_sgm_s'], lp['time_sgm_s'])} "
            f"`lp` ({ms(lp['time_sgm_s'])}, within {pct_small(lp['gap_mean'])} on average, "
            f"{pct_small(lp['gap_max'])} at worst). TA_P's slot assignment (`hungarian`) and "
            f"TA_ECF's auction meet the team capacities on {only}{feasible} of the {n} "
            f"problems (the paper ignores capacity in its allocation step){cost}{greedy}.")


def _advice_coalition(d: dict[str, Any]) -> str:
    groups = sorted(_groups(d).items(), key=lambda g: _size(g[0]))
    sizes = [_size(g) for g, _ in groups]
    lps = [_by_name(s)["lp"] for _, s in groups]
    milps = [_by_name(s)["milp"] for _, s in groups]
    n, f = sum(x["instances"] for x in lps), sum(x["feasible"] for x in lps)
    ratios = [m["time_sgm_s"] / x["time_sgm_s"] for m, x in zip(milps, lps, strict=True)]
    use = "lp" if f == n and min(ratios) > 1 else "milp"
    if min(ratios) > 1:
        lo, hi = round(min(ratios)), round(max(ratios))
        share = f"1/{lo}" if lo == hi else f"1/{lo} to 1/{hi}"
    else:
        share = " to ".join(dict.fromkeys(f"{1 / r:.2g} times" for r in (max(ratios),
                                                                        min(ratios))))
    t = [m["time_sgm_s"] for m in milps]
    grows = "grows from" if all(t[i + 1] > t[i] for i in range(len(t) - 1)) else "goes from"
    gaps = [x["gap_mean"] for x in lps if x["gap_mean"] is not None]
    worst = max((x["gap_max"] for x in lps if x["gap_max"] is not None), default=None)
    where = f"From {sizes[0]} to {sizes[-1]}" if len(sizes) > 1 else f"At {sizes[0]}"
    return (f"- **{where}, use `{use}`**: `lp` is feasible {_on(f, n, 'instance')}, "
            f"{_pcts_small(gaps)} above the optimum on average ({pct_small(worst)} at worst), "
            f"at {share} of `milp`'s time (which {grows} {secs(t[0])} to {secs(t[-1])}).")


def _advice_large(d: dict[str, Any]) -> str:
    group, summary = next(iter(_groups(d).items()))
    s = _by_name(summary)
    lp, milp = s["lp"], s["milp"]
    size = _size(group) if _size(group) != (0, 0) else (1000, 200)
    practical = milp["solved"] == 0 and (milp["gap_mean"] or 0) > (lp["gap_mean"] or 0)
    head = "only `lp` is practical" if practical else "`lp` against `milp`"
    best = "the best allocation found on every instance" if lp["gap_max"] == 0 else \
        f"allocations {pct_small(lp['gap_mean'])} above the best found on average"
    proves = "proves no optimum" if milp["solved"] == 0 else \
        f"proves {milp['solved']} of {milp['instances']} optima"
    bounds = lp.get("bounds_invalid")
    bound = "" if not bounds else f" ({bounds} of them on the wrong side of the best found)"
    return (f"- **At {size}, {head}**: in {secs(lp['time_sgm_s'])} it returns {best}, with a "
            f"lower bound{bound}; `milp` {proves} in its 30 s time limit, and its incumbents "
            f"are {pct_small(milp['gap_mean'])} above the best on average "
            f"({pct_small(milp['gap_max'])} at worst).")


def _advice_flow(docs: dict[str, dict[str, Any]]) -> str:
    fine = []
    for d in docs.values():
        for group, summary in _groups(d).items():
            f = _by_name(summary).get("flow")
            if f and f["feasible"]:
                fine.append(group if f["feasible"] == f["instances"] else
                            f"{group} ({f['feasible']} of {f['instances']})")
    where = "" if not fine else " except on " + ", ".join(fine)
    return ("- `flow` is exact only when every evader's capability is uniform (team-size "
            "quotas); these benchmarks have per-pursuer capabilities, so its quota teams fall "
            f"short (`infeasible`, honestly){where}.")


def _advice_fast(docs: dict[str, dict[str, Any]]) -> str:
    times, gaps, fastest = [], [], True
    for d in (docs["alloc_paper"], docs["alloc_coalition"]):
        for summary in _groups(d).values():
            s = _by_name(summary)
            mine = [s[k] for k in ("greedy", "ecf_auction") if k in s]
            others = [x["time_sgm_s"] for k, x in s.items() if k not in ("greedy", "ecf_auction")]
            times += [x["time_sgm_s"] for x in mine]
            gaps += [x["gap_mean"] for x in mine if x["gap_mean"] is not None]
            fastest &= max(x["time_sgm_s"] for x in mine) < min(others, default=float("inf"))
    return (f"- `greedy` and `ecf_auction` are {'the fastest' if fastest else 'fast'} (at "
            f"most {ms(max(times))}) and {_pcts(gaps)} above the optimum on average, on the "
            "paper's problems and on `random_coalition` up to the sizes above.")


def _advice_orlib(d: dict[str, Any]) -> str:
    groups = _groups(d)
    every = {k: _pool([_by_name(s)[k] for s in groups.values() if k in _by_name(s)])
             for k in ("milp", "lp")}
    gap = [s for g, s in groups.items() if not g.lower().startswith("assign")]
    lp = _pool([_by_name(s)["lp"] for s in gap])
    milp, n = every["milp"], every["milp"]["instances"]
    reaches = f"all {n}" if milp["solved"] == n else f"{milp['solved']} of the {n}"
    feasible = f"all {lp['instances']}" if lp["feasible"] == lp["instances"] else \
        f"{lp['feasible']} of the {lp['instances']}"
    bad = [x.get("bounds_invalid") for s in groups.values() for x in s.values()]
    test = "`tests/test_benchmarks.py`"
    if all(b is None for b in bad):
        bounds = f"each reported bound is checked against the optimum by a test ({test})"
    elif not any(bad):
        bounds = f"every reported bound is on the right side of the optimum (a test checks it, " \
            f"{test})"
    else:
        bounds = f"{sum(b or 0 for b in bad)} reported bounds are on the wrong side of the " \
            f"optimum ({test} fails on them)"
    return (f"- On OR-Library, `milp` reaches {reaches} known optima; `lp` is feasible on "
            f"{feasible} GAP problems, {pct_small(lp['gap_mean'])} from the optimum on "
            f"average ({pct_small(lp['gap_max'])} at worst); {bounds}.")


def alloc_advice(docs: dict[str, dict[str, Any]] | None = None) -> str:
    """The advice of docs/benchmarks.md (which formulation at which size), computed from the
    four ``bench_alloc_*.json`` files."""
    docs = docs or {name: load(f"bench_{name}") for name in ALLOC}
    return "\n".join([_advice_paper(docs["alloc_paper"]),
                      _advice_coalition(docs["alloc_coalition"]),
                      _advice_large(docs["alloc_coalition_large"]), _advice_flow(docs),
                      _advice_fast(docs), _advice_orlib(docs["alloc_orlib"])])
