"""The pursuit simulator (``spec/model.md`` section 7).

:class:`PursuitSimulator` holds the state of one run as arrays (positions, emotions, the
current allocation, captured flags) and advances it with :meth:`PursuitSimulator.step`
(kinematics, capture, decay and the capture/object stimuli: no allocation), and
:meth:`PursuitSimulator.reallocate` (cost matrix over the uncaptured evaders, one call of
the formulation, event and action stimuli). :meth:`PursuitSimulator.run` is the loop:
initial allocation, then steps, re-allocating at every multiple of ``realloc_period`` and
after every step with a capture, until every evader is captured or ``t_max``.
:func:`simulate` is the one-call API.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..cost import compute_costs, minmax
from ..errors import ConfigError, did_you_mean
from ..options import Option
from ..problem import AgentData, AllocationProblem
from ..scenario import COST_OPTIONS, SIMULATION_OPTIONS, Scenario, _section
from . import kinematics as kin
from .result import PursuitResult, Trajectory

__all__ = ["EXTRA_OPTIONS", "PursuitSimulator", "simulate"]

#: Simulator options that are not scenario ``simulation:`` keys.
EXTRA_OPTIONS: tuple[Option, ...] = (
    Option("position_noise", 0.0, float,
           "std of a Gaussian perturbation of every start position (the only randomness)",
           low=0),
)

_EMOTION_KEYS = ("decay_base", "decay_target", "resting_intensity")
_API_KEYS = ("cost", "formulation_options", "record", "progress")


def _seed_doc(seed: Any) -> Any:
    if isinstance(seed, np.random.SeedSequence):
        key = list(seed.spawn_key)
        return {"entropy": seed.entropy, "spawn_key": key} if key else seed.entropy
    return int(seed)


class PursuitSimulator:
    """One pursuit run over a scenario with one formulation.

    Parameters
    ----------
    scenario : Scenario
    formulation : str or formulation instance
        A registered name (made once with ``allocopt.make(name, **formulation_options)``
        and reused at every re-allocation) or an object with ``solve(problem)``.
    seed : int or numpy.random.SeedSequence
        Seeds the run's single ``numpy.random.Generator``. The default dynamics are
        deterministic; randomness enters only through ``position_noise``.
    **options
        Any key of the scenario's ``simulation:`` section (overriding it), plus
        ``position_noise`` (default 0), ``cost`` (a mapping of cost options, e.g.
        ``{"w_emotion": 0}`` for the rational robot), ``formulation_options`` (a mapping),
        ``record`` (bool: keep per-step arrays) and ``progress`` (None, True for a tqdm
        bar on stderr, or a callable ``f(time, n_captured, n_evaders)`` called after
        every allocation).

    Examples
    --------
    >>> from allocopt import load_scenario
    >>> s = load_scenario({"pursuers": [{"pos": [0, 0], "cap": 1, "emotion": [0.5, 0, 0],
    ...     "personality": [0, 0, 0, 0, 0]}], "evaders": [{"pos": [5, 0], "cap": 1}]})
    >>> sim = PursuitSimulator(s, record=True)
    >>> r = sim.run()
    >>> r.status, r.capture_times[0] is not None
    ('terminated', True)
    """

    def __init__(self, scenario: Scenario, formulation: Any = "hungarian", *,
                 seed: Any = 0, **options: Any):
        if not isinstance(scenario, Scenario):
            raise ConfigError("scenario", "must be an allocopt.Scenario (see load_scenario)",
                              type(scenario).__name__)
        self.scenario = scenario
        self._parse_options(options)
        if isinstance(seed, bool) or not isinstance(
                seed, (int, np.integer, np.random.SeedSequence)):
            raise ConfigError("seed", "must be an integer or a numpy.random.SeedSequence", seed)
        if not isinstance(seed, np.random.SeedSequence) and seed < 0:
            raise ConfigError("seed", "must be >= 0", seed)
        self.seed = seed
        self._make_formulation(formulation)
        self._precompute()
        self._warn_combinations()
        self.reset()

    # ------------------------------------------------------------------ setup
    def _parse_options(self, options: dict[str, Any]) -> None:
        known = {o.name: o for o in (*SIMULATION_OPTIONS, *EXTRA_OPTIONS)}
        valid = [*known, *_API_KEYS]
        sim = {**self.scenario.simulation}
        for o in EXTRA_OPTIONS:
            sim.setdefault(o.name, o.default)
        cost = dict(self.scenario.cost_options)
        self.formulation_options: dict[str, Any] = {}
        self.record = False
        self.progress: Any = None
        for key, value in options.items():
            if key in known:
                sim[key] = known[key].check("simulate", value)
            elif key == "cost":
                if not isinstance(value, Mapping):
                    raise ConfigError("simulate option 'cost'",
                                      "must be a mapping of cost options", value)
                cost.update(value)
            elif key == "formulation_options":
                if value is None:
                    value = {}
                if not isinstance(value, Mapping):
                    raise ConfigError("simulate option 'formulation_options'",
                                      "must be a mapping of formulation options", value)
                self.formulation_options = dict(value)
            elif key == "record":
                if not isinstance(value, (bool, np.bool_)):
                    raise ConfigError("simulate option 'record'", "must be true or false", value)
                self.record = bool(value)
            elif key == "progress":
                if not (value is None or isinstance(value, bool) or callable(value)):
                    raise ConfigError("simulate option 'progress'",
                                      "must be None, a bool or a callable", value)
                self.progress = value
            else:
                raise ConfigError(f"simulate option '{key}'",
                                  f"unknown option. {did_you_mean(str(key), valid)}")
        if sim.get("ce_normalization") is not None:
            cost["ce_normalization"] = sim["ce_normalization"]
        self.cost_options = _section("simulate option 'cost'", cost, COST_OPTIONS)
        model = self.scenario.emotion_model
        overrides = {k: sim[k] for k in _EMOTION_KEYS if sim.get(k) is not None}
        if overrides:
            model = model.with_params(**overrides)
        self.model = model
        self.options = sim

    def _make_formulation(self, formulation: Any) -> None:
        if isinstance(formulation, str):
            from ..registry import make

            self.formulation = make(formulation, **self.formulation_options)
            self.formulation_name = formulation
        elif hasattr(formulation, "solve"):
            if self.formulation_options:
                raise ConfigError("simulate option 'formulation_options'",
                                  "only applies when the formulation is given by name")
            self.formulation = formulation
            self.formulation_name = str(getattr(formulation, "name", "")
                                        or type(formulation).__name__)
        else:
            raise ConfigError("formulation", "must be a formulation name or an object with "
                              "solve(problem)", formulation)

    def _precompute(self) -> None:
        s, o, model = self.scenario, self.options, self.model
        self.m, self.k, self.n = s.m, s.k, s.n
        self.dirs = kin.headings(o["n_headings"])
        self.propensity = model.propensity(s.personality)
        rest = model.resting(s.personality)
        rate = model.decay_rate(s.personality)
        self.decay_factor = np.exp(-rate * o["dt"])[:, None]
        # e <- rest + (e - rest) f  ==  e f + rest (1 - f)
        self.decay_offset = rest * (1.0 - self.decay_factor)
        self.rest = rest
        self.ecf_vector = model.ecf_vector
        lo, hi = model.ecf_range
        self.ecf_lo, self.ecf_span = lo, hi - lo
        self.evader_step = o["v_e"] * o["dt"]
        self._speed_base = o["v_e"] + 0.5 * (o["v_p"] - o["v_e"])
        self._speed_gain = 0.5 * (o["v_p"] - o["v_e"])
        self._radius2 = o["capture_radius"] ** 2
        self.n_steps = max(1, int(math.ceil(o["t_max"] / o["dt"] - 1e-9)))
        st = s.stimuli
        self.s_success = st["pursuit_success"]
        self.s_failed = st["pursuit_failed"]
        self.s_risky = st["risky_task"]
        self.s_reward = st["reward_task"]
        self.s_danger = st["dangerous_robot"]
        self.s_uncoop = st["uncooperative_robot"]

    def _warn_combinations(self) -> None:
        o = self.options
        if o["capture_rule"] == "team_capacity":
            cls = type(self.formulation)
            if not getattr(cls, "capacity_teams", True):
                warnings.warn(
                    f"capture_rule 'team_capacity' with formulation '{self.formulation_name}', "
                    "which does not guarantee team capacity: some evaders may never be "
                    "captured (use lp, milp or ecf_auction)", stacklevel=3)
        if self.model.decay_target == "zero" and self.cost_options["ce_normalization"] == "minmax":
            warnings.warn(
                "decay_target 'zero' with ce_normalization 'minmax' is degenerate: C_E keeps "
                "its full [0, 1] spread however small the emotions become, so the slowest-"
                "decaying robot wins every allocation (spec/model.md 3.4); consider "
                "ce_normalization 'fixed' or decay_target 'resting'", stacklevel=3)

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Put the state back to the scenario's start (the same seed gives the same start)."""
        s = self.scenario
        self.rng = np.random.default_rng(self.seed)
        self.pursuer_pos = np.array(s.pursuer_pos, dtype=float)
        self.evader_pos = np.array(s.evader_pos, dtype=float)
        noise = self.options["position_noise"]
        if noise > 0:
            self.pursuer_pos += self.rng.normal(0.0, noise, self.pursuer_pos.shape)
            self.evader_pos += self.rng.normal(0.0, noise, self.evader_pos.shape)
        self.emotion = np.array(s.emotion, dtype=float)
        self.assignment = np.full(self.m, -1, dtype=int)
        self.captured = np.zeros(self.k, dtype=bool)
        self.capture_time = np.full(self.k, np.nan)
        self.step_index = 0
        self.distance = np.zeros(self.m)
        self.idle_time = 0.0
        self.uncovered_time = 0.0
        self.history: list[dict[str, Any]] = []
        self.switches = 0
        self._danger_prev = np.zeros(self.m, dtype=bool)
        self._uncoop_prev = np.zeros(self.m, dtype=bool)
        self._rec: dict[str, list] | None = (
            {k: [] for k in ("times", "pursuer_pos", "evader_pos", "emotion", "ecf",
                             "assignment", "captured")} if self.record else None)

    @property
    def time(self) -> float:
        """Current time ``step_index * dt`` (computed, never accumulated)."""
        return round(self.step_index * self.options["dt"], 12)

    @property
    def done(self) -> bool:
        """Every evader captured."""
        return bool(self.captured.all())

    def ecf01(self) -> np.ndarray:
        """Current ECF of each pursuer rescaled to [0, 1] (sets its speed)."""
        e = (self.emotion @ self.ecf_vector - self.ecf_lo) / self.ecf_span
        return np.clip(e, 0.0, 1.0)

    def pursuer_speed(self) -> np.ndarray:
        """``v_e + (v_p - v_e) (0.5 + 0.5 ecf01_i)`` per pursuer (model.md 7, [choice])."""
        o = self.options
        return o["v_e"] + (o["v_p"] - o["v_e"]) * (0.5 + 0.5 * self.ecf01())

    def _stimulate(self, rows: np.ndarray, stimulus: np.ndarray) -> None:
        """Apply a stimulus to the actual emotions of some pursuers (always bayes_clip)."""
        if rows.size == 0:
            return
        self.emotion[rows] = self.model.stimulate(
            self.emotion[rows], None, stimulus, update="bayes_clip",
            propensity=self.propensity[rows])

    # ------------------------------------------------------------------ one step
    def step(self) -> np.ndarray:
        """Advance one ``dt``: headings, simultaneous moves, capture, decay, stimuli.

        No allocation happens here (so the step can be timed on its own). Captured
        evaders' teams receive ``pursuit_success`` and disband (their pursuers idle until
        the next allocation).

        Returns
        -------
        (k,) bool array
            Evaders captured in this step.
        """
        o = self.options
        dt = o["dt"]
        P, E, a = self.pursuer_pos, self.evader_pos, self.assignment
        free = ~self.captured
        ai = np.flatnonzero(a >= 0)
        tj = a[ai]
        team_size = np.bincount(tj, minlength=self.k)
        self.idle_time += (self.m - ai.size) * dt
        self.uncovered_time += int(np.count_nonzero(free & (team_size == 0))) * dt
        # ECF-dependent speed v_e + (v_p - v_e)(0.5 + 0.5 ecf01), assigned pursuers only
        f01 = (self.emotion[ai] @ self.ecf_vector - self.ecf_lo) / self.ecf_span
        np.minimum(np.maximum(f01, 0.0, out=f01), 1.0, out=f01)
        step_p = (self._speed_base + self._speed_gain * f01) * dt
        # --- scores against start-of-step positions (simultaneous moves)
        off = P[ai] - E[tj]                      # (a, 2): own evader only
        od = off @ self.dirs.T                   # (a, h)
        qp = kin.attraction_headings(off, step_p, self.dirs, od)
        fj = np.flatnonzero(free)
        if o["repulsion"] == "all":
            score = kin.repulsion_all(E[fj], P, self.evader_step, self.dirs, o["force_scale"])
        else:
            rr = np.einsum("ij,ij->i", off, off)
            score = kin.repulsion_team(od, rr, tj, self.evader_step, self.k,
                                       o["force_scale"])[fj]
            lone = team_size[fj] == 0            # no team: flee from all pursuers (eq. 16)
            if lone.any():
                score[lone] = kin.repulsion_all(E[fj[lone]], P, self.evader_step, self.dirs,
                                                o["force_scale"])
        qe = kin.choose_min(score)
        # --- moves
        P[ai] += step_p[:, None] * self.dirs[qp]
        E[fj] += self.evader_step * self.dirs[qe]
        self.distance[ai] += step_p
        self.step_index += 1
        # --- capture (eq. 17): a team member within the radius after the move
        if o["capture_rule"] == "any":
            new_off = P[ai] - E[tj]
            near = np.einsum("ij,ij->i", new_off, new_off) <= self._radius2
            newly = np.zeros(self.k, dtype=bool)
            newly[tj[near]] = True
        else:
            newly = kin.capture_mask(P, E, a, self.captured, o["capture_radius"],
                                     o["capture_rule"], self.scenario.pursuer_cap,
                                     self.scenario.evader_cap)
        # --- decay towards the resting emotion (eq. 6)
        self.emotion *= self.decay_factor
        self.emotion += self.decay_offset
        if newly.any():
            self._handle_captures(newly)
        if o["object_stimuli"]:
            self._object_stimuli()
        return newly

    def _handle_captures(self, newly: np.ndarray) -> None:
        self.captured |= newly
        self.capture_time[newly] = self.time
        a = self.assignment
        team = np.flatnonzero((a >= 0) & newly[np.maximum(a, 0)])
        self._stimulate(team, self.s_success)
        a[team] = -1                              # the team disbands

    def _object_stimuli(self) -> None:
        """``dangerous_robot`` and ``uncooperative_robot`` (options; on the rising edge)."""
        s, o = self.scenario, self.options
        fj = np.flatnonzero(~self.captured)
        diff = self.pursuer_pos[:, None, :] - self.evader_pos[None, fj, :]
        near = np.einsum("ijk,ijk->ij", diff, diff) <= o["sense_radius"] ** 2
        bigger = s.evader_cap[None, fj] > s.pursuer_cap[:, None]
        danger = (near & bigger).any(axis=1)
        self._stimulate(np.flatnonzero(danger & ~self._danger_prev), self.s_danger)
        self._danger_prev = danger
        a = self.assignment
        low = (self.ecf01() < o["threshold"]) & (a >= 0)
        n_low = np.bincount(a[low], minlength=self.k)
        uncoop = (a >= 0) & ((n_low[np.maximum(a, 0)] - low) > 0)
        self._stimulate(np.flatnonzero(uncoop & ~self._uncoop_prev), self.s_uncoop)
        self._uncoop_prev = uncoop

    # ------------------------------------------------------------------ allocation
    def build_problem(self) -> tuple[AllocationProblem, Any, np.ndarray]:
        """The allocation problem of the current state, over the uncaptured evaders.

        Returns
        -------
        problem : AllocationProblem
            Cost matrix recomputed from current positions and emotions (plus the switch
            penalty), pursuer capacities as capability, evader capacities as demand, and
            ``agents.current`` = the allocation in force, in subset indices.
        costs : CostMatrices
            The cost model's matrices (without the switch penalty).
        free : (k',) int array
            The full indices of the uncaptured evaders (columns of the problem).
        """
        s = self.scenario
        free = np.flatnonzero(~self.captured)
        costs = compute_costs(
            pursuer_pos=self.pursuer_pos, evader_pos=self.evader_pos[free], wage=s.wage,
            pursuer_cap=s.pursuer_cap, evader_cap=s.evader_cap[free], reward=s.reward[free],
            emotion=self.emotion, personality=s.personality, model=self.model,
            stimuli=s.stimuli, propensity=self.propensity, **self.cost_options)
        to_sub = np.full(self.k, -1, dtype=int)
        to_sub[free] = np.arange(free.size)
        a = self.assignment
        current = np.where(a >= 0, to_sub[np.maximum(a, 0)], -1)
        cost = costs.cost
        pen = self.options["switch_penalty"]
        if pen > 0:
            has = current >= 0
            extra = np.where(has[:, None], pen, 0.0) * np.ones((1, free.size))
            extra[np.flatnonzero(has), current[has]] = 0.0
            cost = cost + extra
        ecf = self.emotion @ self.ecf_vector
        agents = AgentData(ecf=ecf, ecf01=self.ecf01(), wage=s.wage, pursuer_cap=s.pursuer_cap,
                           reward=s.reward[free], evader_cap=s.evader_cap[free],
                           distance=costs.distance, current=current)
        problem = AllocationProblem(cost, capability=s.pursuer_cap, demand=s.evader_cap[free],
                                    agents=agents)
        return problem, costs, free

    def reallocate(self, trigger: str = "period") -> dict[str, Any] | None:
        """Recompute the cost matrix, call the formulation, apply the stimuli.

        A pursuer moved off an uncaptured evader receives ``pursuit_failed``; a pursuer
        *given a new evader* then receives ``risky_task`` and ``reward_task`` scaled by the
        section 4 terms ``minmax(risk)_ij`` and ``minmax(reward)_ij`` of this cost matrix.
        A pursuer that keeps its evader receives nothing. An infeasible or failed
        allocation is kept as it is (possibly empty) and recorded.

        Returns the history entry (None when every evader is captured).
        """
        if self.done:
            return None
        problem, costs, free = self.build_problem()
        alloc = self.formulation.solve(problem)
        sub = np.asarray(alloc.assignment, dtype=int)
        new = np.where(sub >= 0, free[np.maximum(sub, 0)], -1)
        old = self.assignment
        switched = np.flatnonzero((old >= 0) & (new != old))
        given = np.flatnonzero((new >= 0) & (new != old))
        self._stimulate(switched, self.s_failed)
        if given.size:
            js = sub[given]
            n_risk = minmax(costs.risk)[given, js]
            n_rew = minmax(self.scenario.reward[free])[js]
            self._stimulate(given, n_risk[:, None] * self.s_risky)
            self._stimulate(given, n_rew[:, None] * self.s_reward)
        self.assignment = new
        self.switches += int(switched.size)
        entry = {
            "time": self.time, "trigger": trigger, "assignment": new.tolist(),
            "status": alloc.status, "objective": alloc.objective, "message": alloc.message,
            "solve_time_s": float(alloc.solve_time_s), "switched": switched.tolist(),
            "stimulated": given.tolist(),
        }
        self.history.append(entry)
        if callable(self.progress) and not isinstance(self.progress, bool):
            self.progress(self.time, int(self.captured.sum()), self.k)
        return entry

    # ------------------------------------------------------------------ the loop
    def _record(self) -> None:
        if self._rec is None:
            return
        r = self._rec
        r["times"].append(self.time)
        r["pursuer_pos"].append(self.pursuer_pos.copy())
        r["evader_pos"].append(self.evader_pos.copy())
        r["emotion"].append(self.emotion.copy())
        r["ecf"].append(self.emotion @ self.ecf_vector)
        r["assignment"].append(self.assignment.copy())
        r["captured"].append(self.captured.copy())

    def _period_crossed(self) -> bool:
        period, dt = self.options["realloc_period"], self.options["dt"]
        n = self.step_index
        return math.floor(n * dt / period + 1e-9) > math.floor((n - 1) * dt / period + 1e-9)

    def run(self) -> PursuitResult:
        """Run from the start to termination or ``t_max`` and return the result."""
        self.reset()
        bar = self._progress_bar()
        self.reallocate("initial")
        newly = kin.capture_mask(self.pursuer_pos, self.evader_pos, self.assignment,
                                 self.captured, self.options["capture_radius"],
                                 self.options["capture_rule"], self.scenario.pursuer_cap,
                                 self.scenario.evader_cap)
        if newly.any():  # a team member already within the radius at t = 0
            self._handle_captures(newly)
            self.reallocate("capture")
        self._record()
        while self.step_index < self.n_steps and not self.done:
            newly = self.step()
            if not self.done and self.step_index < self.n_steps:
                period = self._period_crossed()
                if newly.any() or period:
                    self.reallocate("capture" if newly.any() else "period")
            self._record()
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        return self.result()

    def _progress_bar(self):
        if self.progress is not True:
            return None
        try:
            from tqdm import tqdm
        except ImportError:  # optional extra
            return None
        import sys

        return tqdm(total=self.n_steps, file=sys.stderr, desc="pursuit", leave=False)

    def result(self) -> PursuitResult:
        """The :class:`PursuitResult` of the state reached so far."""
        times = [None if np.isnan(t) else float(t) for t in self.capture_time]
        terminated = self.done
        traj = None
        if self._rec is not None and self._rec["times"]:
            r = self._rec
            ecf = np.array(r["ecf"])
            traj = Trajectory(
                times=np.array(r["times"]), pursuer_pos=np.array(r["pursuer_pos"]),
                evader_pos=np.array(r["evader_pos"]), emotion=np.array(r["emotion"]),
                ecf=ecf, ecf01=np.clip((ecf - self.ecf_lo) / self.ecf_span, 0.0, 1.0),
                assignment=np.array(r["assignment"]), captured=np.array(r["captured"]))
        cap_pos = [self.evader_pos[j].tolist() if self.captured[j] else None
                   for j in range(self.k)]
        return PursuitResult(
            status="terminated" if terminated else "truncated",
            total_time=float(np.nanmax(self.capture_time)) if terminated else None,
            sum_capture_times=float(np.sum(self.capture_time)) if terminated else None,
            capture_times=times, t_end=self.time, steps=self.step_index,
            distance=self.distance.copy(), reallocations=max(0, len(self.history) - 1),
            switches=self.switches, idle_time=float(self.idle_time),
            uncovered_time=float(self.uncovered_time),
            solve_times=[h["solve_time_s"] for h in self.history], history=self.history,
            seed=_seed_doc(self.seed), formulation=self.formulation_name, trajectory=traj,
            options={**self.options, "cost": dict(self.cost_options),
                     "formulation_options": dict(self.formulation_options)},
            capture_positions=cap_pos,
        )


def simulate(scenario: Scenario, formulation: str = "hungarian", *, seed: Any = 0,
             **options: Any) -> PursuitResult:
    """Simulate a pursuit with re-allocation (``spec/model.md`` section 7).

    Parameters
    ----------
    scenario : Scenario
    formulation : str
        Registered formulation name (``hungarian``, ``lp``, ``milp``, ``flow``,
        ``greedy``, ``ecf_auction``), made once and reused at every re-allocation.
    seed : int or numpy.random.SeedSequence
        Seeds the run's only random stream (used by ``position_noise``; the default
        dynamics are deterministic). The global RNG is never touched.
    **options
        Simulation keys (``dt``, ``t_max``, ``n_headings``, ``repulsion``,
        ``capture_rule``, ``switch_penalty``, ``object_stimuli``, ..., and
        ``position_noise``), ``cost`` (cost-option overrides, ``{"w_emotion": 0}`` is the
        rational robot), ``formulation_options``, ``record`` and ``progress``. See
        :class:`PursuitSimulator`.

    Returns
    -------
    PursuitResult

    Raises
    ------
    ConfigError
        An unknown or invalid option, named (with a did-you-mean).

    Examples
    --------
    >>> from allocopt.calibrate import table2_scenario
    >>> r = simulate(table2_scenario("table2"))
    >>> r.history[0]["assignment"], r.status
    ([1, 0], 'terminated')
    """
    return PursuitSimulator(scenario, formulation, seed=seed, **options).run()

