"""Shared test helpers: the shared/ folder beside the checkout, and a CLI runner."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT / ".." / "shared"
ORLIB = SHARED / "data" / "orlib"


def shared_file(*parts: str) -> Path:
    """A file of ../shared, or skip the test (the project must run without it)."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"{path} is not present (../shared is optional)")
    return path


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run the real ``allocopt`` command line in a subprocess."""
    env = dict(os.environ, PYTHONWARNINGS="ignore::DeprecationWarning")
    return subprocess.run([sys.executable, "-m", "allocopt", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd or ROOT, env=env, timeout=300)


def cli_json(*args: str) -> dict:
    r = cli(*args, "--json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)
