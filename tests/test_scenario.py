"""Scenario loading and validation at the boundary (issue 2, item 2)."""

import copy
import math

import numpy as np
import pytest
import yaml

from allocopt import ConfigError, load_scenario, random_scenario
from allocopt.emotion import EMOTIONS_6

from .helpers import cli

BASE = {
    "emotions": ["joy", "anger", "fear"],
    "pursuers": [
        {"pos": [30, 50], "cap": 4, "wage": 1, "emotion": [0.8134, 0.6662, 0.6225],
         "personality": [-0.2373, -0.6777, 0.5162, 0.7422, -0.2984]},
        {"pos": [50, 30], "cap": 4, "wage": 1, "emotion": [0.8134, 0.6662, 0.6225],
         "personality": [0.9759, -0.6591, -0.4844, -0.2064, -0.8520]},
    ],
    "evaders": [{"pos": [50, 50], "cap": 8, "reward": 200},
                {"pos": [30, 30], "cap": 10, "reward": 230}],
    "cost": {"w_pursuit": 1, "w_emotion": 1, "w_distance": 0.5, "w_wage": 0.5},
    "emotion_model": {"preset": "default"},
}


def edit(path, value):
    """BASE with the value at a dotted path replaced (or a key added)."""
    d = copy.deepcopy(BASE)
    node = d
    keys = path
    for key in keys[:-1]:
        node = node[key]
    node[keys[-1]] = value
    return d


# (name, document or raw text, expected field path in the message, rule fragment)
CASES = [
    ("unknown top key", edit(["pursuer"], []), "pursuer", "Did you mean 'pursuers'"),
    ("unknown agent key", edit(["pursuers", 0, "personalty"], [0] * 5),
     "pursuers[0].personalty", "Did you mean 'personality'"),
    ("unknown cost key", edit(["cost", "w_emoton"], 1), "cost.w_emoton",
     "Did you mean 'w_emotion'"),
    ("unknown simulation key", edit(["simulation"], {"n_heading": 8}), "simulation.n_heading",
     "Did you mean 'n_headings'"),
    ("unknown preset", edit(["emotion_model", "preset"], "tabel2"), "emotion_model.preset",
     "Did you mean 'table2'"),
    ("wrong personality length", edit(["pursuers", 1, "personality"], [0.1] * 4),
     "pursuers[1].personality", "must have 5 values"),
    ("wrong emotion length", edit(["pursuers", 0, "emotion"], [0.1, 0.2]),
     "pursuers[0].emotion", "must have 3 values"),
    ("wrong pos length", edit(["evaders", 1, "pos"], [1, 2, 3]), "evaders[1].pos",
     "must have 2 values"),
    ("emotion above 1", edit(["pursuers", 0, "emotion"], [0.5, 1.5, 0.2]),
     "pursuers[0].emotion[1]", "must be in [0, 1]"),
    ("emotion below 0", edit(["pursuers", 1, "emotion"], [-0.1, 0.5, 0.2]),
     "pursuers[1].emotion[0]", "must be in [0, 1]"),
    ("personality out of range", edit(["pursuers", 0, "personality"], [0, 0, 0, 0, -1.2]),
     "pursuers[0].personality[4]", "must be in [-1, 1]"),
    ("zero pursuer capacity", edit(["pursuers", 1, "cap"], 0), "pursuers[1].cap", "must be > 0"),
    ("negative evader capacity", edit(["evaders", 0, "cap"], -3), "evaders[0].cap",
     "must be > 0"),
    ("negative wage", edit(["pursuers", 0, "wage"], -1), "pursuers[0].wage", "must be >= 0"),
    ("negative reward", edit(["evaders", 1, "reward"], -5), "evaders[1].reward", "must be >= 0"),
    ("NaN", edit(["evaders", 0, "pos"], [float("nan"), 1]), "evaders[0].pos[0]", "finite"),
    ("infinity", edit(["pursuers", 0, "cap"], float("inf")), "pursuers[0].cap", "finite"),
    ("empty pursuers", edit(["pursuers"], []), "pursuers", "at least one"),
    ("empty evaders", edit(["evaders"], []), "evaders", "at least one"),
    ("missing field", edit(["pursuers", 0], {"pos": [0, 0], "cap": 1}),
     "pursuers[0].emotion", "is required"),
    ("string number", edit(["pursuers", 0, "cap"], "four"), "pursuers[0].cap", "must be a number"),
    ("bad emotion space", edit(["emotions"], ["joy", "fear"]), "emotions", "must be"),
    ("bad stimulus", edit(["stimuli"], {"risky_task": [0, 2, 1]}), "stimuli.risky_task[1]",
     "[-1, 1]"),
    ("unknown stimulus", edit(["stimuli"], {"risky_tsk": [0, 1, 1]}), "stimuli.risky_tsk",
     "Did you mean 'risky_task'"),
    ("bad rho", edit(["emotion_model"], {"preset": "default", "rho": 2}), "emotion_model.rho",
     "[0, 1]"),
    ("bad dt", edit(["simulation"], {"dt": 0}), "simulation.dt", "must be > 0"),
]
RAW = [
    ("malformed YAML", "pursuers: [\n  - {pos: [1, 2]\n", "malformed YAML"),
    ("binary garbage", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", "binary"),
    ("python object tag", "pursuers: !!python/object/apply:os.system ['echo hacked']\n",
     "unsupported YAML tag"),
    ("not a mapping", "- 1\n- 2\n", "must be a YAML mapping"),
    ("not UTF-8", b"pursuers: \xe9\xe9\n", "not UTF-8"),
]


def write(tmp_path, doc):
    f = tmp_path / "s.yaml"
    if isinstance(doc, bytes):
        f.write_bytes(doc)
    elif isinstance(doc, str):
        f.write_text(doc)
    else:
        f.write_text(yaml.safe_dump(doc))
    return f


def test_base_scenario_loads():
    s = load_scenario(BASE)
    assert (s.m, s.k, s.n) == (2, 2, 3)
    np.testing.assert_array_equal(s.evader_cap, [8, 10])


@pytest.mark.parametrize(("name", "doc", "where", "rule"), CASES, ids=[c[0] for c in CASES])
def test_bad_scenario_is_config_error_naming_file_field_rule(tmp_path, name, doc, where, rule):
    f = write(tmp_path, doc)
    with pytest.raises(ConfigError) as exc:
        load_scenario(f)
    msg = str(exc.value)
    assert msg.startswith(f"{f}: {where}"), msg
    assert rule in msg


@pytest.mark.parametrize(("name", "doc", "where", "rule"), CASES + [
    (n, d, "", r) for n, d, r in RAW], ids=[c[0] for c in CASES] + [c[0] for c in RAW])
def test_bad_scenario_on_the_cli_exits_2_with_one_line(tmp_path, name, doc, where, rule):
    f = write(tmp_path, doc)
    r = cli("costs", "--scenario", f)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"allocopt: error: {f}: {where}"), lines[0]
    assert rule in lines[0]
    assert "Traceback" not in r.stderr and r.stdout == ""


def test_value_is_named_in_the_message(tmp_path):
    f = write(tmp_path, edit(["pursuers", 0, "personality"], [0, 0, 0, 0, -1.2]))
    with pytest.raises(ConfigError, match=r"\(got -1.2\)"):
        load_scenario(f)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_scenario(tmp_path / "none.yaml")


def test_six_emotion_scenario():
    d = copy.deepcopy(BASE)
    d["emotions"] = list(EMOTIONS_6)
    for p in d["pursuers"]:
        p["emotion"] = [0.5] * 6
    s = load_scenario(d)
    assert s.n == 6 and s.emotion.shape == (2, 6)
    assert s.stimuli["reward_task"].tolist() == [1, 0, 0, 0, 0, 0]


def test_simulation_section_defaults_and_overrides():
    s = load_scenario(edit(["simulation"], {"dt": 0.05, "decay_target": "zero"}))
    assert s.simulation["dt"] == 0.05 and s.simulation["n_headings"] == 8
    assert s.emotion_model.decay_target == "zero"


def test_round_trip_through_to_dict(tmp_path):
    s = random_scenario(5, 2, rng=4)
    f = write(tmp_path, s.to_dict())
    t = load_scenario(f)
    np.testing.assert_allclose(t.emotion, s.emotion)
    np.testing.assert_allclose(t.evader_pos, s.evader_pos)


def test_random_scenario_is_deterministic_and_respects_distributions():
    a = random_scenario(10, 5, rng=np.random.default_rng(7))
    b = random_scenario(10, 5, rng=np.random.default_rng(7))
    c = random_scenario(10, 5, rng=np.random.default_rng(8))
    np.testing.assert_array_equal(a.pursuer_pos, b.pursuer_pos)
    assert not np.array_equal(a.pursuer_pos, c.pursuer_pos)
    assert ((a.pursuer_pos >= 0) & (a.pursuer_pos <= 50)).all()
    assert set(a.pursuer_cap) <= set(range(1, 6)) and set(a.evader_cap) <= set(range(1, 11))
    assert ((a.reward >= 100) & (a.reward <= 300)).all()
    assert ((a.wage >= 0.5) & (a.wage <= 2)).all()
    assert a.pursuer_cap.sum() >= a.evader_cap.sum()


def test_random_scenario_does_not_touch_global_rng():
    state = np.random.get_state()[1].copy()  # noqa: NPY002 - checking the global RNG
    random_scenario(10, 5, rng=3)
    assert (np.random.get_state()[1] == state).all()  # noqa: NPY002


def test_random_scenario_unattainable_capacity_is_a_clear_error():
    with pytest.raises(ConfigError, match="never reached total evader capacity"):
        random_scenario(2, 10, rng=0)
    s = random_scenario(2, 10, rng=0, require_capacity=False)
    assert s.m == 2


def test_random_scenario_bad_arguments():
    with pytest.raises(ConfigError, match="n_pursuers"):
        random_scenario(0, 2)
    with pytest.raises(ConfigError, match="Did you mean 'reward'"):
        random_scenario(3, 1, rewrd=(1, 2))
    assert math.isfinite(random_scenario(3, 1, reward=(5, 5)).reward[0])


def test_random_scenario_sections_are_validated_and_applied():
    s = random_scenario(6, 2, rng=1, simulation={"decay_target": "zero", "dt": 0.2},
                        cost={"w_emotion": 0}, emotion_model={"preset": "table2"})
    assert s.emotion_model.decay_target == "zero" and s.simulation["dt"] == 0.2
    assert s.cost_options["w_emotion"] == 0.0
    assert round(s.emotion_model.kappa, 4) == 0.6179
    with pytest.raises(ConfigError, match="simulation.n_heading"):
        random_scenario(6, 2, rng=1, simulation={"n_heading": 3})
