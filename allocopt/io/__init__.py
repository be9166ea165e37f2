"""File readers and writers of allocopt.

:mod:`allocopt.io.orlib` reads the OR-Library known-answer instances
(``read_assign``, ``read_gap``, ``GapInstance``).
"""

from __future__ import annotations

from .orlib import GapInstance, read_assign, read_gap, read_gap_instance

__all__ = ["GapInstance", "read_assign", "read_gap", "read_gap_instance"]
