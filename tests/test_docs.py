"""The docs site builds, and the CLI reference keeps up with --help."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from allocopt.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]


def test_mkdocs_builds_strict(tmp_path):
    if shutil.which("mkdocs") is None and not (Path(sys.executable).parent / "mkdocs").exists():
        pytest.skip("mkdocs is not installed (pip install -e '.[docs]')")
    exe = shutil.which("mkdocs") or str(Path(sys.executable).parent / "mkdocs")
    r = subprocess.run([exe, "build", "--strict", "-d", str(tmp_path / "site")], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "site" / "index.html").exists()


def test_every_cli_option_is_documented():
    text = (ROOT / "docs" / "cli.md").read_text()
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        assert f"## allocopt {name}" in text, f"docs/cli.md has no section for {name}"
        section = text.split(f"## allocopt {name}", 1)[1].split("\n## ", 1)[0]
        for action in p._actions:
            for opt in action.option_strings:
                if opt in ("-h", "--help"):
                    continue
                assert opt in section, f"docs/cli.md, allocopt {name}: {opt} is not documented"


def test_docs_nav_lists_every_page():
    nav = (ROOT / "mkdocs.yml").read_text()
    for page in (ROOT / "docs").glob("*.md"):
        assert re.search(rf"\b{page.name}\b", nav), f"{page.name} is not in mkdocs.yml nav"
