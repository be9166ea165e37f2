"""Scenarios: pursuers and evaders as arrays (struct of arrays), YAML loading and
validation, and the random scenario generator of ``spec/model.md`` section 10.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .emotion import EMOTIONS_3, EMOTIONS_6, EmotionModel, StimulusTable, preset_parameters
from .errors import ConfigError, did_you_mean
from .options import Option

__all__ = [
    "COST_OPTIONS",
    "SIMULATION_OPTIONS",
    "Scenario",
    "load_scenario",
    "random_scenario",
]

#: The ``cost:`` section (``spec/model.md`` section 4).
COST_OPTIONS: tuple[Option, ...] = (
    Option("w_pursuit", 1.0, float, "weight of the pursuit cost C_R (eq. 9)", low=0),
    Option("w_emotion", 1.0, float, "weight of the emotional cost C_E (eq. 9)", low=0),
    Option("w_distance", 0.5, float, "weight of distance inside C_R (eq. 10)", low=0),
    Option("w_wage", 0.5, float, "weight of wage inside C_R (eq. 10)", low=0),
    Option("ce_normalization", "minmax", str, "how F becomes C_E", choices=("minmax", "fixed")),
)

#: The ``simulation:`` section (``spec/model.md`` sections 7 and 10). The emotion-model
#: keys of section 10 (decay_base, decay_target, resting_intensity) belong to
#: ``emotion_model:`` and ``ce_normalization`` to ``cost:``; they are accepted here too.
SIMULATION_OPTIONS: tuple[Option, ...] = (
    Option("n_headings", 8, int, "number of candidate headings", low=1),
    Option("force_scale", 1.0, float, "force scale gamma (eqs. 15-16)", low=0, low_open=True),
    Option("capture_radius", 1.0, float, "capture distance k (eq. 17)", low=0, low_open=True),
    Option("v_e", 1.0, float, "evader speed", low=0),
    Option("v_p", 1.5, float, "top pursuer speed", low=0),
    Option("dt", 0.1, float, "time step", low=0, low_open=True),
    Option("t_max", 500.0, float, "horizon", low=0, low_open=True),
    Option("realloc_period", 5.0, float, "periodic re-allocation interval", low=0, low_open=True),
    Option("switch_penalty", 0.0, float, "cost of moving a pursuer off its evader", low=0),
    Option("sense_radius", 10.0, float, "range of object stimuli", low=0),
    Option("capture_rule", "any", str, "who captures", choices=("any", "team_capacity")),
    Option("repulsion", "team", str, "evaders flee their team or all pursuers",
           choices=("team", "all")),
    Option("object_stimuli", False, bool, "apply dangerous/uncooperative robot stimuli"),
    Option("threshold", 0.3, float, "ECF threshold of an uncooperative robot", low=0, high=1),
    Option("threshold_hysteresis", 0.05, float, "ECF threshold hysteresis", low=0, high=1),
    Option("decay_base", None, float, "overrides emotion_model.decay_base", low=0, none_ok=True),
    Option("decay_target", None, str, "overrides emotion_model.decay_target",
           choices=("resting", "zero"), none_ok=True),
    Option("resting_intensity", None, float, "overrides emotion_model.resting_intensity", low=0,
           none_ok=True),
    Option("ce_normalization", None, str, "overrides cost.ce_normalization",
           choices=("minmax", "fixed"), none_ok=True),
)

_TOP_KEYS = ("name", "description", "emotions", "pursuers", "evaders", "cost", "emotion_model",
             "stimuli", "simulation")
_PURSUER_KEYS = ("pos", "cap", "wage", "emotion", "personality")
_EVADER_KEYS = ("pos", "cap", "reward")


@dataclass(frozen=True, eq=False)
class Scenario:
    """A pursuit-evasion scenario, agents stored as arrays.

    Attributes
    ----------
    emotions : tuple of str
    pursuer_pos : (m, 2) array
    pursuer_cap : (m,) array, > 0
    wage : (m,) array, >= 0
    emotion : (m, n) array in [0, 1]
    personality : (m, 5) array in [-1, 1]
    evader_pos : (k, 2) array
    evader_cap : (k,) array, > 0
    reward : (k,) array, >= 0
    cost_options : dict
        The ``cost:`` section with defaults filled in.
    emotion_model : EmotionModel
    stimuli : StimulusTable
    simulation : dict
        The ``simulation:`` section with defaults filled in.
    name : str
    meta : dict
        Provenance (source file, generator seed, ...).
    """

    emotions: tuple[str, ...]
    pursuer_pos: np.ndarray
    pursuer_cap: np.ndarray
    wage: np.ndarray
    emotion: np.ndarray
    personality: np.ndarray
    evader_pos: np.ndarray
    evader_cap: np.ndarray
    reward: np.ndarray
    cost_options: dict[str, Any] = field(default_factory=dict)
    emotion_model: EmotionModel | None = None
    stimuli: StimulusTable | None = None
    simulation: dict[str, Any] = field(default_factory=dict)
    name: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if self.emotion_model is None:
            object.__setattr__(self, "emotion_model", EmotionModel(emotions=self.emotions))
        if self.stimuli is None:
            object.__setattr__(self, "stimuli", StimulusTable(self.emotions))
        object.__setattr__(self, "cost_options",
                           _section("cost", self.cost_options, COST_OPTIONS))
        object.__setattr__(self, "simulation",
                           _section("simulation", self.simulation, SIMULATION_OPTIONS))

    @property
    def m(self) -> int:
        """Number of pursuers."""
        return int(self.pursuer_pos.shape[0])

    @property
    def k(self) -> int:
        """Number of evaders."""
        return int(self.evader_pos.shape[0])

    @property
    def n(self) -> int:
        """Number of basic emotions."""
        return len(self.emotions)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (e.g. positions and emotions of a later state)."""
        return replace(self, **changes)

    def with_cost(self, **cost_options: Any) -> Scenario:
        """A copy with some ``cost:`` options changed (``w_emotion=0`` is the rational robot)."""
        return replace(self, cost_options={**self.cost_options, **cost_options})

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a YAML-ready dict (the format of ``spec/interfaces.md``)."""
        model = self.emotion_model.to_dict()
        model.pop("emotions")
        sim = {k: v for k, v in self.simulation.items() if v is not None}
        return {
            "name": self.name,
            "emotions": list(self.emotions),
            "pursuers": [
                {"pos": self.pursuer_pos[i].tolist(), "cap": float(self.pursuer_cap[i]),
                 "wage": float(self.wage[i]), "emotion": self.emotion[i].tolist(),
                 "personality": self.personality[i].tolist()}
                for i in range(self.m)
            ],
            "evaders": [
                {"pos": self.evader_pos[j].tolist(), "cap": float(self.evader_cap[j]),
                 "reward": float(self.reward[j])}
                for j in range(self.k)
            ],
            "cost": dict(self.cost_options),
            "emotion_model": {k: (list(v) if isinstance(v, tuple) else v)
                              for k, v in model.items()},
            "stimuli": self.stimuli.to_dict(),
            "simulation": sim,
        }

    def __repr__(self) -> str:
        return f"Scenario(name={self.name!r}, m={self.m}, k={self.k}, emotions={self.emotions})"


# ---------------------------------------------------------------------- validation helpers
def _section(where: str, values: Mapping[str, Any] | None, spec: tuple[Option, ...]) -> dict:
    if values is None:
        values = {}
    if not isinstance(values, Mapping):
        raise ConfigError(where, "must be a mapping", values)
    known = {o.name: o for o in spec}
    out = {}
    for key, value in values.items():
        if key not in known:
            raise ConfigError(f"{where}.{key}", f"unknown key. {did_you_mean(str(key), known)}")
        if isinstance(value, float) and math.isnan(value):
            raise ConfigError(f"{where}.{key}", "must not be NaN", value)
        if value is None and not known[key].none_ok:
            out[key] = known[key].default
            continue
        try:
            out[key] = known[key].check("", value)
        except ConfigError as exc:
            raise ConfigError(f"{where}.{key}", exc.what, exc.got) from None
    for o in spec:
        out.setdefault(o.name, o.default)
    return out


def _number(where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(where, "must be a number", v)
    v = float(v)
    if not math.isfinite(v):
        raise ConfigError(where, "must be a finite number (no NaN or infinity)", v)
    return v


def _at_least(where: str, v: Any, low: float = 0.0, *, strict: bool = False) -> float:
    """A finite number ``>= low`` (``> low`` when ``strict``)."""
    x = _number(where, v)
    if x < low or (strict and x == low):
        raise ConfigError(where, f"must be {'>' if strict else '>='} {low:g}", x)
    return x


def _vector(where: str, v: Any, n: int, lo: float | None = None, hi: float | None = None,
            label: str = "") -> list[float]:
    if not isinstance(v, (list, tuple)):
        raise ConfigError(where, f"must be a list of {n} numbers", v)
    if len(v) != n:
        raise ConfigError(where, f"must have {n} values{label}", len(v))
    out = [_number(f"{where}[{q}]", x) for q, x in enumerate(v)]
    if lo is not None and hi is not None:
        for q, x in enumerate(out):
            if not lo <= x <= hi:
                raise ConfigError(f"{where}[{q}]", f"must be in [{lo:g}, {hi:g}]", x)
    return out


def _agents(where: str, items: Any, keys: tuple[str, ...], required: tuple[str, ...],
            kind: str) -> list[Mapping]:
    if not isinstance(items, list):
        raise ConfigError(where, f"must be a list of {kind}", items)
    if not items:
        raise ConfigError(where, f"must list at least one {kind[:-1]} (empty team)", items)
    for i, item in enumerate(items):
        w = f"{where}[{i}]"
        if not isinstance(item, Mapping):
            raise ConfigError(w, "must be a mapping of " + ", ".join(keys), item)
        for key in item:
            if key not in keys:
                raise ConfigError(f"{w}.{key}", f"unknown key. {did_you_mean(str(key), keys)}")
        for key in required:
            if key not in item:
                raise ConfigError(f"{w}.{key}", "is required", None)
    return items


def _emotion_space(where: str, v: Any) -> tuple[str, ...]:
    if v is None:
        return EMOTIONS_3
    if not isinstance(v, list) or tuple(v) not in (EMOTIONS_3, EMOTIONS_6):
        raise ConfigError(where, f"must be {list(EMOTIONS_3)} or {list(EMOTIONS_6)} "
                          "(in this order)", v)
    return tuple(v)


def _emotion_model(where: str, cfg: Any, emotions: tuple[str, ...]) -> EmotionModel:
    if cfg is None:
        cfg = {}
    if not isinstance(cfg, Mapping):
        raise ConfigError(where, "must be a mapping", cfg)
    names = [n for n in EmotionModel.parameter_names() if n != "emotions"]
    allowed = ["preset", *names]
    for key in cfg:
        if key not in allowed:
            raise ConfigError(f"{where}.{key}", f"unknown key. {did_you_mean(str(key), allowed)}")
    preset = cfg.get("preset", "default")
    if not isinstance(preset, str):
        raise ConfigError(f"{where}.preset", "must be a preset name", preset)
    try:
        params = preset_parameters(preset)
    except ConfigError as exc:
        raise ConfigError(f"{where}.preset", exc.what, preset) from None
    for key, value in cfg.items():
        if key == "preset":
            continue
        if key == "pad_weights":
            value = tuple(_vector(f"{where}.pad_weights", value, 3, 0, 1))
        elif key in ("beta", "rho", "kappa", "decay_base", "resting_intensity"):
            value = _number(f"{where}.{key}", value)
        elif not isinstance(value, str):
            raise ConfigError(f"{where}.{key}", "must be a string", value)
        params[key] = value
    try:
        return EmotionModel(emotions=emotions, **params)
    except ConfigError as exc:
        field_name = exc.where.split(".")[-1]
        raise ConfigError(f"{where}.{field_name}", exc.what, exc.got) from None


def _sections(model_cfg: Any, cost_cfg: Any, sim_cfg: Any, emotions: tuple[str, ...]
              ) -> tuple[EmotionModel, dict, dict]:
    """Validate the emotion_model, cost and simulation sections; apply the section-10 keys
    given under ``simulation:`` to the model and the cost options they belong to."""
    model = _emotion_model("emotion_model", model_cfg, emotions)
    cost = _section("cost", cost_cfg, COST_OPTIONS)
    sim = _section("simulation", sim_cfg, SIMULATION_OPTIONS)
    overrides = {k: sim[k] for k in ("decay_base", "decay_target", "resting_intensity")
                 if sim[k] is not None}
    if overrides:
        try:
            model = model.with_params(**overrides)
        except ConfigError as exc:
            raise ConfigError(f"simulation.{exc.where.split('.')[-1]}", exc.what,
                              exc.got) from None
    if sim["ce_normalization"] is not None:
        cost["ce_normalization"] = sim["ce_normalization"]
    return model, cost, sim


def scenario_from_dict(data: Any, source: str = "") -> Scenario:
    """Build a validated :class:`Scenario` from a parsed YAML mapping.

    Errors name ``source`` (the file) and the field path.
    """
    prefix = f"{source}: " if source else ""
    try:
        return _from_dict(data, source)
    except ConfigError as exc:
        if prefix and not exc.where.startswith(prefix):
            raise ConfigError(prefix + exc.where, exc.what, exc.got) from None
        raise


def _from_dict(data: Any, source: str) -> Scenario:
    if not isinstance(data, Mapping):
        raise ConfigError("scenario", "must be a YAML mapping with pursuers and evaders",
                          type(data).__name__)
    for key in data:
        if key not in _TOP_KEYS:
            raise ConfigError(str(key), f"unknown key. {did_you_mean(str(key), _TOP_KEYS)}")
    for key in ("pursuers", "evaders"):
        if key not in data:
            raise ConfigError(key, "is required", None)
    emotions = _emotion_space("emotions", data.get("emotions"))
    n = len(emotions)
    pursuers = _agents("pursuers", data["pursuers"], _PURSUER_KEYS,
                       ("pos", "cap", "emotion", "personality"), "pursuers")
    evaders = _agents("evaders", data["evaders"], _EVADER_KEYS, ("pos", "cap"), "evaders")
    ppos, pcap, wage, emo, per = [], [], [], [], []
    for i, p in enumerate(pursuers):
        w = f"pursuers[{i}]"
        ppos.append(_vector(f"{w}.pos", p["pos"], 2))
        pcap.append(_at_least(f"{w}.cap", p["cap"], strict=True))
        wage.append(_at_least(f"{w}.wage", p.get("wage", 1.0)))
        emo.append(_vector(f"{w}.emotion", p["emotion"], n, 0, 1, f" (one per emotion {emotions})"))
        per.append(_vector(f"{w}.personality", p["personality"], 5, -1, 1, " (O, C, E, A, N)"))
    epos, ecap, rew = [], [], []
    for j, e in enumerate(evaders):
        w = f"evaders[{j}]"
        epos.append(_vector(f"{w}.pos", e["pos"], 2))
        ecap.append(_at_least(f"{w}.cap", e["cap"], strict=True))
        rew.append(_at_least(f"{w}.reward", e.get("reward", 0.0)))
    model, cost, sim = _sections(data.get("emotion_model"), data.get("cost"),
                                 data.get("simulation"), emotions)
    stim_cfg = data.get("stimuli")
    if stim_cfg is not None and not isinstance(stim_cfg, Mapping):
        raise ConfigError("stimuli", "must be a mapping of stimulus name -> values", stim_cfg)
    stimuli = StimulusTable(emotions, stim_cfg or {}, where="stimuli")
    name = data.get("name", Path(source).stem if source else "")
    return Scenario(
        emotions=emotions,
        pursuer_pos=np.array(ppos), pursuer_cap=np.array(pcap), wage=np.array(wage),
        emotion=np.array(emo), personality=np.array(per),
        evader_pos=np.array(epos), evader_cap=np.array(ecap), reward=np.array(rew),
        cost_options=cost, emotion_model=model, stimuli=stimuli, simulation=sim,
        name=str(name), meta={"source": source} if source else {},
    )


def load_scenario(path_or_dict: str | Path | Mapping[str, Any]) -> Scenario:
    """Load and validate a scenario from a YAML file (or an already parsed dict).

    YAML is read with ``yaml.safe_load`` only: Python object tags are rejected.

    Raises
    ------
    ConfigError
        Naming the file, the field path (``pursuers[3].personality``), the rule and the
        value.

    Examples
    --------
    >>> s = load_scenario({"pursuers": [{"pos": [0, 0], "cap": 4, "wage": 1,
    ...     "emotion": [0.5, 0.5, 0.5], "personality": [0, 0, 0, 0, 0]}],
    ...     "evaders": [{"pos": [3, 4], "cap": 2, "reward": 100}]})
    >>> s.m, s.k, s.emotions
    (1, 1, ('joy', 'anger', 'fear'))
    """
    if isinstance(path_or_dict, Mapping):
        return scenario_from_dict(path_or_dict)
    path = Path(path_or_dict)
    data = read_yaml(path)
    return scenario_from_dict(data, str(path))


def read_yaml(path: Path) -> Any:
    """Read a YAML file safely, turning every failure into a :class:`ConfigError`."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(str(path), "file not found") from None
    except IsADirectoryError:
        raise ConfigError(str(path), "is a directory, not a YAML file") from None
    except OSError as exc:
        raise ConfigError(str(path), f"cannot be read: {exc.strerror}") from None
    if b"\x00" in raw:
        raise ConfigError(str(path), "is not a text YAML file (binary data)",
                          raw[:16])
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), f"is not UTF-8 text (byte {exc.start})",
                          raw[exc.start:exc.start + 4]) from None
    try:
        return yaml.safe_load(text)
    except yaml.constructor.ConstructorError as exc:
        mark = exc.problem_mark
        loc = f" at line {mark.line + 1}" if mark else ""
        raise ConfigError(str(path), f"unsupported YAML tag{loc}; only plain YAML is read "
                          "(safe loading)", exc.problem) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        loc = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(str(path), f"malformed YAML: {loc}{problem}") from None


# ---------------------------------------------------------------------- random scenarios
#: Distributions of ``spec/model.md`` section 10 (low, high); ``*_cap`` are integers.
RANDOM_DEFAULTS: dict[str, tuple[float, float]] = {
    "position": (0.0, 50.0),
    "evader_cap": (1, 10),
    "reward": (100.0, 300.0),
    "pursuer_cap": (1, 5),
    "wage": (0.5, 2.0),
}


def random_scenario(
    n_pursuers: int,
    n_evaders: int,
    *,
    rng: np.random.Generator | int | None = None,
    emotions: tuple[str, ...] | list[str] = EMOTIONS_3,
    require_capacity: bool = True,
    max_draws: int = 1000,
    cost: Mapping[str, Any] | None = None,
    emotion_model: Mapping[str, Any] | None = None,
    simulation: Mapping[str, Any] | None = None,
    **distributions: tuple[float, float],
) -> Scenario:
    """A random scenario with the distributions of ``spec/model.md`` section 10.

    Positions uniform in ``position``^2, evader capacity uniform integer in
    ``evader_cap``, reward uniform in ``reward``, pursuer capacity uniform integer in
    ``pursuer_cap``, wage uniform in ``wage``, emotion uniform in [0, 1]^n, personality
    uniform in [-1, 1]^5. Redrawn from the same stream until the total pursuer capacity
    reaches the total evader capacity (eq. 14), at most ``max_draws`` times.

    Parameters
    ----------
    n_pursuers, n_evaders : int
    rng : numpy.random.Generator or int, optional
        The random stream (an int is a seed; None means seed 0). The global RNG is never
        used.
    emotions : sequence of str
    require_capacity : bool
        Enforce eq. 14 by redrawing.
    max_draws : int
    cost, emotion_model, simulation : mapping, optional
        The scenario's sections, as in a YAML file.
    **distributions : (low, high)
        Overrides of ``position``, ``evader_cap``, ``reward``, ``pursuer_cap``, ``wage``.

    Examples
    --------
    >>> s = random_scenario(10, 5, rng=1)
    >>> s.m, s.k, bool(s.pursuer_cap.sum() >= s.evader_cap.sum())
    (10, 5, True)
    >>> bool((random_scenario(10, 5, rng=1).emotion == s.emotion).all())
    True
    """
    for name, value in (("n_pursuers", n_pursuers), ("n_evaders", n_evaders)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ConfigError(name, "must be an integer >= 1", value)
    dist = dict(RANDOM_DEFAULTS)
    for key, value in distributions.items():
        if key not in dist:
            raise ConfigError(key, f"unknown distribution. {did_you_mean(key, dist)}")
        if (not isinstance(value, (list, tuple)) or len(value) != 2
                or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in value)
                or value[0] > value[1]):
            raise ConfigError(key, "must be a (low, high) pair of finite numbers, low <= high",
                              value)
        dist[key] = (value[0], value[1])
    for key in ("evader_cap", "pursuer_cap"):
        if dist[key][0] <= 0:
            raise ConfigError(key, "capacities must be > 0", dist[key])
    if dist["reward"][0] < 0 or dist["wage"][0] < 0:
        raise ConfigError("reward/wage", "must be >= 0", (dist["reward"], dist["wage"]))
    seed = None
    if rng is None or isinstance(rng, (int, np.integer)):
        seed = 0 if rng is None else int(rng)
        rng = np.random.default_rng(seed)
    elif not isinstance(rng, np.random.Generator):
        raise ConfigError("rng", "must be a numpy.random.Generator or an integer seed", rng)
    emotions = _emotion_space("emotions", list(emotions))
    m, k, n = int(n_pursuers), int(n_evaders), len(emotions)
    lo, hi = dist["position"]
    draw = 0
    for draw in range(1, max_draws + 1):  # noqa: B007 - the count is recorded in meta
        ppos = rng.uniform(lo, hi, size=(m, 2))
        epos = rng.uniform(lo, hi, size=(k, 2))
        ecap = rng.integers(int(dist["evader_cap"][0]), int(dist["evader_cap"][1]), size=k,
                            endpoint=True).astype(float)
        rew = rng.uniform(*dist["reward"], size=k)
        pcap = rng.integers(int(dist["pursuer_cap"][0]), int(dist["pursuer_cap"][1]), size=m,
                            endpoint=True).astype(float)
        wage = rng.uniform(*dist["wage"], size=m)
        emo = rng.uniform(0.0, 1.0, size=(m, n))
        per = rng.uniform(-1.0, 1.0, size=(m, 5))
        if not require_capacity or pcap.sum() >= ecap.sum():
            break
    else:
        raise ConfigError(
            "random_scenario",
            f"total pursuer capacity never reached total evader capacity (eq. 14) in "
            f"{max_draws} draws with {m} pursuers and {k} evaders; use more pursuers, "
            "other capacity ranges, or require_capacity=False", (m, k))
    model, cost_opts, sim = _sections(dict(emotion_model or {}), dict(cost or {}),
                                      dict(simulation or {}), emotions)
    return Scenario(
        emotions=emotions, pursuer_pos=ppos, pursuer_cap=pcap, wage=wage, emotion=emo,
        personality=per, evader_pos=epos, evader_cap=ecap, reward=rew,
        cost_options=cost_opts, emotion_model=model, simulation=sim,
        name=f"random-{m}x{k}",
        meta={"generator": "random", "seed": seed, "draws": draw,
              "distributions": {k_: list(v) for k_, v in dist.items()}},
    )
