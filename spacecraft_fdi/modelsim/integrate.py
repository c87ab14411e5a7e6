# SPDX-License-Identifier: Apache-2.0
"""Fixed-step RK4 on the sample grid, sensor noise, and the result record.

The grid is the sample stamps ``t_k = k * period_ns`` (integer ns, ``period_ns =
round(1e9 / rate_hz)``; the integrator uses ``t_k = k * period_ns * 1e-9`` s, so its times are
exactly the stamps). Each sample interval takes ``substeps`` classical RK4 steps of
``h = period / substeps``:

* inputs: a held profile (``hold: true``, the ``step`` default) gives ``v(t_k)`` over the whole
  interval; any other is evaluated at each RK4 stage time (``t``, ``t + h/2``, ``t + h``), so a
  smooth profile keeps RK4's fourth order;
* faults are evaluated at the step times (the start of each RK4 step, with the state there, for
  ``scale``) and held through the step's four stages. A fault that only enters a measurement
  equation is therefore exact at every sample; one that enters the dynamics sees a staircase of
  the sub-step (use ``substeps`` to refine it);
* the outputs (every measured and unknown signal) are computed from the states, inputs and
  faults at the samples, all at once with the compiled output function; then white Gaussian
  noise ``N(0, sigma^2)`` is added to each noisy measured signal, per sample. Noise is a sensor
  effect: the model's own equations never see it.

Determinism: ``numpy.random.SeedSequence(seed)`` spawns one generator per measured signal of
the model, in model order, whether it is noisy or not; the same model, scenario and seed give
the same samples bit for bit, and adding noise to one signal does not change another's draws.

Example:
    >>> from spacecraft_fdi.model import model_from_dict
    >>> from spacecraft_fdi.modelsim.compile import compile_model
    >>> from spacecraft_fdi.modelsim.scenario import model_scenario_from_dict
    >>> m = model_from_dict({"name": "lag", "parameters": {"a": 1.0},
    ...     "signals": {"unknown": ["x"], "measured": ["y"], "inputs": ["u"]}, "faults": ["f"],
    ...     "equations": [{"id": "E1", "lhs": "x", "expr": "der(x) = -a*x + u"},
    ...                   {"id": "E2", "lhs": "y", "expr": "y = x + f"}]})
    >>> sc = model_scenario_from_dict({"duration": 1.0, "rate_hz": 10.0, "inputs": {"u": 1.0}})
    >>> r = simulate(compile_model(m), sc)
    >>> round(float(r.truth["x"][-1]), 6), int(r.stamps_ns[-1])     # exact: 1 - exp(-0.9)
    (0.59343, 900000000)
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from spacecraft_fdi.errors import ScenarioError
from spacecraft_fdi.modelsim.compile import CompiledModel, FloatArray
from spacecraft_fdi.modelsim.scenario import FaultSpec, ModelScenario, Profile, check_scenario

BoolArray = np.ndarray[tuple[int], np.dtype[np.bool_]]
IntArray = np.ndarray[tuple[int], np.dtype[np.int64]]


@dataclass(frozen=True)
class SimResult:
    """What one run of the model-driven simulator produced (arrays of one entry per sample).

    Attributes:
        model: Model name.
        level: Model level simulated.
        scenario: Scenario name.
        seed: Noise seed used.
        stamps_ns: Sample stamps, integer ns from 0.
        signals: Measured signal (after faults and noise) or input (the profile at the stamp)
            -> sampled values: what the sensors and the command stream report.
        truth: State or unknown signal -> true value (noise-free, the model's own value).
        faults: Fault symbol -> its value at the stamp (0 where no fault acts): ground truth.
        active: Fault symbol -> whether a scenario fault acts on it at the stamp (its window
            and, if intermittent, its on-phase; a scale fault on a zero ``h`` is active at 0).
        states: State variables (keys of :attr:`truth` that the integrator carried).
        period_ns: The sample period of the grid (ns); streams are sampled on it
            (:func:`~spacecraft_fdi.modelsim.streams.stream_samples`).
        dropped: Signal -> samples a ``dropout`` fault removed (signals with one only).
        signal_faults: Signal -> what ``signal:``-target faults changed its reading by (0
            where none acts; signals with such a fault only).
        signal_active: Signal -> whether a ``signal:``-target fault acts on it.
    """

    model: str
    level: str
    scenario: str
    seed: int
    stamps_ns: IntArray
    signals: Mapping[str, FloatArray] = field(repr=False)
    truth: Mapping[str, FloatArray] = field(repr=False)
    faults: Mapping[str, FloatArray] = field(repr=False)
    active: Mapping[str, BoolArray] = field(repr=False)
    states: tuple[str, ...] = ()
    period_ns: int = 0
    dropped: Mapping[str, BoolArray] = field(default_factory=lambda: MappingProxyType({}),
                                             repr=False)
    signal_faults: Mapping[str, FloatArray] = field(
        default_factory=lambda: MappingProxyType({}), repr=False)
    signal_active: Mapping[str, BoolArray] = field(
        default_factory=lambda: MappingProxyType({}), repr=False)

    @property
    def times_s(self) -> FloatArray:
        """Sample times, s."""
        return np.asarray(self.stamps_ns, dtype=np.float64) * 1e-9


class _Faults:
    """The fault vector as a function of time (and state, for scale)."""

    def __init__(self, system: CompiledModel, specs: tuple[FaultSpec, ...]) -> None:
        self.system = system
        self.n = len(system.faults)
        self.index = {f: i for i, f in enumerate(system.faults)}
        self.scale_index = {f: i for i, f in enumerate(system.scale_faults)}
        model = [(s.fault, s) for s in specs if not s.sensor_effect and s.fault is not None]
        self.additive = [(self.index[f], s) for f, s in model if s.type != "scale"]
        self.scaled = [(self.index[f], self.scale_index[f], s)
                       for f, s in model if s.type == "scale"]

    def __call__(self, t: float, x: FloatArray, u: FloatArray) -> FloatArray:
        f = np.zeros(self.n)
        for i, spec in self.additive:
            f[i] += spec.shape(t)
        if self.scaled:
            factors = [(i, j, spec.shape(t)) for i, j, spec in self.scaled]
            if any(k != 0.0 for _i, _j, k in factors):
                base = self.system.scale_base_of(x, u, np.zeros(self.n))
                for i, j, k in factors:
                    f[i] += k * base[j]
        return f

    def active(self, t: float) -> list[int]:
        return [i for i, s in self.additive if s.active(t)] + \
            [i for i, _j, s in self.scaled if s.active(t)]


PROGRESS_STEPS = 256
"""``simulate(progress=...)`` is called every this many samples (not per step)."""


def simulate(system: CompiledModel, scenario: ModelScenario, *, seed: int | None = None,
             duration: float | None = None,
             progress: Callable[[float], None] | None = None) -> SimResult:
    """Run ``scenario`` on ``system`` (module docstring); ``seed``/``duration`` override the
    scenario's. ``progress`` (optional) is called with the simulated time (s from the start)
    every :data:`PROGRESS_STEPS` samples and at the end.

    Raises:
        ScenarioError: the scenario does not fit the model (:func:`check_scenario`), a bad
            override, or the integration left the finite numbers (the message says at which
            time and which state).
    """
    check_scenario(scenario, system)
    if duration is not None and not (duration > 0 and np.isfinite(duration)):
        raise ScenarioError(f"duration must be a finite number > 0 s, got {duration!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ScenarioError(f"seed must be an integer >= 0, got {seed!r}")
    seed = scenario.seed if seed is None else seed
    span = scenario.duration if duration is None else duration
    n = max(1, round(span * scenario.rate_hz))
    period_ns = scenario.period_ns
    stamps = np.arange(n, dtype=np.int64) * period_ns
    dt = period_ns * 1e-9
    sub = scenario.substeps
    h = dt / sub

    profiles: list[Profile] = [scenario.inputs[name] for name in system.inputs]
    held = [p.hold for p in profiles]
    faults = _Faults(system, scenario.faults)
    nx, nu, nf = len(system.states), len(system.inputs), len(system.faults)

    def inputs_at(t: float, t_sample: float) -> FloatArray:
        return np.array([p.value(t_sample if hd else t) for p, hd in zip(profiles, held)],
                        dtype=np.float64)

    if system.loop is not None:
        system.loop.set_guess(scenario.initial)
    x = np.array([scenario.initial.get(s, 0.0) for s in system.states], dtype=np.float64)
    xs = np.empty((nx, n))
    us = np.empty((nu, n))
    fs = np.empty((nf, n))
    act = np.zeros((nf, n), dtype=bool)
    rhs = system.rhs
    tk = 0.0
    with np.errstate(over="ignore", invalid="ignore"), _at_time(scenario, lambda: tk):
        for k in range(n):
            tk = k * dt
            uk = inputs_at(tk, tk)
            xs[:, k] = x
            us[:, k] = uk
            fs[:, k] = faults(tk, x, uk)
            act[faults.active(tk), k] = True
            if k == n - 1:
                break
            if progress is not None and not k % PROGRESS_STEPS:
                progress(tk)
            for j in range(sub):
                t = tk + j * h
                u0 = uk if j == 0 else inputs_at(t, tk)
                fv = fs[:, k] if j == 0 else faults(t, x, u0)
                um = inputs_at(t + 0.5 * h, tk)
                u1 = inputs_at(t + h, tk)
                k1 = rhs(x, u0, fv)
                k2 = rhs(x + 0.5 * h * k1, um, fv)
                k3 = rhs(x + 0.5 * h * k2, um, fv)
                k4 = rhs(x + h * k3, u1, fv)
                x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if not np.all(np.isfinite(x)):
                bad = system.states[int(np.flatnonzero(~np.isfinite(x))[0])]
                raise ScenarioError(f"{scenario.source}: the integration diverged: state '{bad}' "
                                    f"is {x[system.states.index(bad)]} at t = {tk + dt:g} s "
                                    f"(rate_hz {scenario.rate_hz:g}, substeps {sub}; a stiffer "
                                    f"model needs more substeps)")

    if progress is not None:
        progress(span)
    with _at_time(scenario, None):
        ys = system.outputs_of(xs, us, fs)
    out = dict(zip(system.outputs, ys))
    effects = [spec for spec in scenario.faults if spec.sensor_effect]
    n_noise = sum(1 for spec in effects if spec.type == "noise")
    rngs = np.random.SeedSequence(seed).spawn(len(system.measured) + n_noise)
    signals: dict[str, FloatArray] = {}
    clean: dict[str, FloatArray] = {}
    for name, ss in zip(system.measured, rngs):
        values = np.array(out[name], dtype=np.float64)
        clean[name] = values.copy()
        sigma = scenario.noise.get(name, 0.0)
        if sigma > 0.0:
            values = values + np.random.default_rng(ss).normal(0.0, sigma, n)
        signals[name] = values
    for i, name in enumerate(system.inputs):
        signals[name] = us[i].copy()
        clean[name] = us[i].copy()
    fault_values = {f: fs[i].copy() for i, f in enumerate(system.faults)}
    fault_active = {f: act[i].copy() for i, f in enumerate(system.faults)}
    dropped: dict[str, BoolArray] = {}
    sig_dev: dict[str, FloatArray] = {}
    sig_act: dict[str, BoolArray] = {}
    noise_rngs = iter(rngs[len(system.measured):])
    times = stamps.astype(np.float64) * 1e-9
    for spec in effects:
        _apply_effect(spec, system, times, signals, clean, dropped, sig_dev, sig_act,
                      fault_values, fault_active,
                      np.random.default_rng(next(noise_rngs)) if spec.type == "noise" else None)
    truth = {name: np.array(out[name], dtype=np.float64) for name in system.unknown}
    for i, name in enumerate(system.states):
        truth[name] = xs[i].copy()
    return SimResult(
        model=system.name, level=system.level, scenario=scenario.name, seed=seed,
        stamps_ns=stamps,
        signals=MappingProxyType(signals),
        truth=MappingProxyType(truth),
        faults=MappingProxyType(fault_values),
        active=MappingProxyType(fault_active),
        states=system.states,
        period_ns=period_ns,
        dropped=MappingProxyType(dropped),
        signal_faults=MappingProxyType(sig_dev),
        signal_active=MappingProxyType(sig_act),
    )


@contextlib.contextmanager
def _at_time(scenario: ModelScenario, when: Callable[[], float] | None) -> Iterator[None]:
    """Name the scenario (and the simulated time) in an algebraic loop's Newton failure."""
    try:
        yield
    except ScenarioError as e:
        if str(e).startswith("algebraic loop"):
            at = f" at t = {when():g} s" if when is not None else " (outputs at the samples)"
            raise ScenarioError(f"{scenario.source}: {e}{at}") from None
        raise


def _apply_effect(spec: FaultSpec, system: CompiledModel, times: FloatArray,
                  signals: dict[str, FloatArray], clean: Mapping[str, FloatArray],
                  dropped: dict[str, BoolArray], sig_dev: dict[str, FloatArray],
                  sig_act: dict[str, BoolArray], fault_values: dict[str, FloatArray],
                  fault_active: dict[str, BoolArray],
                  rng: np.random.Generator | None) -> None:
    """Apply one reading-level fault (a ``signal:`` target or a sensor effect on a fault
    symbol's measured signal) to ``signals`` in place, and record its truth."""
    if spec.signal is not None:
        name, coeff = spec.signal, 1.0
    else:
        assert spec.fault is not None
        name, _h, coeff = system.scale_bases[spec.fault]
    on = np.fromiter((spec.active(t) for t in times), dtype=bool, count=times.size)
    if not on.any():
        return
    values = signals[name]
    before = values.copy()
    m = spec.magnitude
    kind = spec.type
    if kind == "dropout":
        dropped[name] = dropped.get(name, np.zeros(times.size, dtype=bool)) | on
    elif kind == "stuck":
        if m is None:
            first = int(np.flatnonzero(on)[0])
            m = float(before[first - 1] if first > 0 else before[0])
        values[on] = m
    elif kind == "saturation":
        assert m is not None
        values[on] = m
    elif kind == "noise":
        assert m is not None and rng is not None
        values[on] += rng.normal(0.0, m, int(on.sum()))
    elif kind == "scale":
        assert m is not None
        values[on] += m * clean[name][on]
    else:   # bias, step, drift, intermittent on a reading
        values[on] += np.array([spec.shape(t) for t in times[on]])
    dev = np.where(on, values - before, 0.0)
    if spec.signal is not None:
        sig_dev[name] = sig_dev.get(name, np.zeros(times.size)) + dev
        sig_act[name] = sig_act.get(name, np.zeros(times.size, dtype=bool)) | on
    else:
        assert spec.fault is not None
        fault_values[spec.fault] = fault_values[spec.fault] + dev / coeff
        fault_active[spec.fault] = fault_active[spec.fault] | on

