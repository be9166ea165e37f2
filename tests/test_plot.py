"""Figures of a run (allocopt.plot): trajectories, emotion traces, animated GIF."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from allocopt import ConfigError, load_scenario, simulate

PIL = pytest.importorskip("PIL.Image")
pytest.importorskip("matplotlib")

from allocopt import plot  # noqa: E402

SCEN = Path(__file__).resolve().parents[1] / "benchmarks" / "scenarios"


@pytest.fixture(scope="module")
def run51():
    return simulate(load_scenario(SCEN / "table2_section51.yaml"), record=True)


def _has_colour(img, hexcol, tol=12, min_pixels=30):
    rgb = np.asarray(img.convert("RGB")).astype(int)
    target = np.array([int(hexcol[i:i + 2], 16) for i in (1, 3, 5)])
    return int((np.abs(rgb - target).max(axis=2) <= tol).sum()) >= min_pixels


def test_trajectory_png_shows_both_teams(run51, tmp_path):
    out = tmp_path / "traj.png"
    fig = plot.plot_trajectories(run51, out)
    img = PIL.open(out)
    assert img.size[0] > 200 and img.size[1] > 200
    for j in (0, 1):
        assert _has_colour(img, plot.TEAM_COLOURS[j]), j
    assert not _has_colour(img, plot.TEAM_COLOURS[2])
    ax = fig.axes[0]
    assert len(ax.lines) == 2                       # one path per evader
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "evader 1 and its team" in texts and "capture" in texts


def test_emotion_traces(run51, tmp_path):
    out = tmp_path / "emo.png"
    fig = plot.plot_emotions(run51, out)
    top, bottom = fig.axes
    assert len(top.lines) >= 2 * 3 and len(bottom.lines) >= 2
    PIL.open(out).verify()


def test_animation_has_bounded_frames(run51, tmp_path):
    out = plot.animate(run51, tmp_path / "run.gif", max_frames=7, dpi=40)
    img = PIL.open(out)
    assert img.format == "GIF"
    assert 2 <= img.n_frames <= 7


def test_needs_a_recorded_run(tmp_path):
    r = simulate(load_scenario(SCEN / "table2_section51.yaml"), t_max=1.0)
    with pytest.raises(ConfigError, match="record=True"):
        plot.plot_trajectories(r)


def test_missing_matplotlib_is_a_clear_error(monkeypatch, run51):
    for name in [n for n in sys.modules if n == "matplotlib" or n.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(ConfigError, match="allocopt\\[plots\\]"):
        plot.plot_trajectories(run51)
