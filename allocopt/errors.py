"""Exceptions raised at allocopt's boundaries.

Every message has the form ``<where>: <what is wrong> (got <value>)`` so that a
user can find the offending field without reading a traceback.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["AllocoptError", "ConfigError", "did_you_mean"]


class AllocoptError(Exception):
    """Base class of allocopt's own exceptions."""


class ConfigError(AllocoptError, ValueError):
    """Bad input: a file, a field, an option or an argument breaks a rule.

    Parameters
    ----------
    where : str
        The file and field path, or the argument name (``"s.yaml: pursuers[3].personality"``).
    what : str
        The rule that is broken.
    got : object, optional
        The offending value; omitted from the message when not given.

    Examples
    --------
    >>> str(ConfigError("pursuers[0].cap", "must be > 0", -1))
    'pursuers[0].cap: must be > 0 (got -1)'
    """

    _MISSING = object()

    def __init__(self, where: str, what: str, got: object = _MISSING):
        self.where = where
        self.what = what
        self.got = got
        msg = f"{where}: {what}" if where else what
        if got is not ConfigError._MISSING:
            msg += f" (got {_short(got)})"
        super().__init__(msg)


def _short(value: object, limit: int = 120) -> str:
    text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def did_you_mean(name: str, valid: Iterable[str]) -> str:
    """Return a hint naming the closest valid name and listing all of them.

    Examples
    --------
    >>> did_you_mean("hungarain", ["hungarian", "lp"])
    "Did you mean 'hungarian'? Available: hungarian, lp"
    """
    valid = sorted(valid)
    close = difflib.get_close_matches(str(name), valid, n=1)
    hint = f"Did you mean '{close[0]}'? " if close else ""
    return f"{hint}Available: {', '.join(valid)}"
