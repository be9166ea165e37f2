"""Declared, validated options (used by formulations and by scenario sections)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ConfigError

__all__ = ["Option"]


@dataclass(frozen=True)
class Option:
    """One option of a formulation.

    Parameters
    ----------
    name : str
    default : object
    kind : type or tuple of types
        Accepted types; ``int`` is accepted where ``float`` is asked for.
    doc : str
    choices : tuple, optional
        The allowed values.
    low, high : float, optional
        Inclusive bounds for numbers.
    low_open, high_open : bool
        Make the corresponding bound exclusive.
    none_ok : bool
        Accept ``None``.
    """

    name: str
    default: Any
    kind: type | tuple[type, ...]
    doc: str
    choices: tuple | None = None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    none_ok: bool = False

    def check(self, owner: str, value: Any) -> Any:
        where = f"{owner} option '{self.name}'" if owner else self.name
        if value is None and self.none_ok:
            return None
        kinds = self.kind if isinstance(self.kind, tuple) else (self.kind,)
        if float in kinds and isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            value = float(value)
        if isinstance(value, np.floating):
            value = float(value)
        if bool not in kinds and isinstance(value, bool) and (int in kinds or float in kinds):
            raise ConfigError(where, f"must be a number ({self.doc})", value)
        if not isinstance(value, kinds):
            names = " or ".join(k.__name__ for k in kinds)
            raise ConfigError(where, f"must be of type {names}", value)
        if self.choices is not None and value not in self.choices:
            raise ConfigError(where, f"must be one of {', '.join(map(str, self.choices))}", value)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if not np.isfinite(value) and not (self.high is None and value == np.inf):
                raise ConfigError(where, "must be finite", value)
            if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
                op = ">" if self.low_open else ">="
                raise ConfigError(where, f"must be {op} {self.low:g}", value)
            if self.high is not None and (
                value > self.high or (self.high_open and value == self.high)
            ):
                op = "<" if self.high_open else "<="
                raise ConfigError(where, f"must be {op} {self.high:g}", value)
        return value
