# SPDX-License-Identifier: Apache-2.0
"""The derivation: everything ``build_pipeline`` derives with sympy, from the cache when it can.

Given the model and the ARRs, :func:`derive_residuals` generates the residuals
(``residuals/generate.py``), compiles the bank (``residuals/compile.py``), classifies each
fault's way into each residual (``residuals/sensitivity.py``), adds the sensor hypotheses the
model's own faults do not cover (:func:`sensor_hypotheses`) and the fault-size estimator's
responses (:func:`estimator_responses`). It sits in the fdi layer because it combines all of
those for the pipeline; the residual layer below knows nothing of pipelines or hypotheses.

The result is stored once in the on-disk cache (keys and model stand-in:
``residuals/cache.py``; mechanics: ``spacecraft_fdi/diskcache.py``) as plain data, and later
processes load it without importing sympy: the residuals and the rewritten sensor residuals
are then lazy (:class:`_LazyResiduals`, derived with sympy on first use only).

Example (a sensor hypothesis is named after the unit's fault):
    >>> "f_w1" + SENSOR_SUFFIX
    'f_w1.sensor'
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from spacecraft_fdi import diskcache
from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.errors import ConfigError, ResidualError
from spacecraft_fdi.model.model import Model
from spacecraft_fdi.residuals import cache
from spacecraft_fdi.residuals.compile import FilterSpec, ResidualBank, filter_numbers
from spacecraft_fdi.residuals.generate import Residual, derivative_order
from spacecraft_fdi.residuals.sensitivity import ESTIMABLE

if TYPE_CHECKING:
    import sympy as sp


SENSOR_SUFFIX = ".sensor"
"""Name suffix of a sensor-fault hypothesis: ``f_w1.sensor`` is the measurement of unit
``wheel1`` (its tachometer), beside the model's fault ``f_w1`` of that unit."""


@dataclass(frozen=True)
class _Shifted:
    """A residual rewritten with a sensor fault on one measured signal (``fault_expr`` only,
    what :func:`fault_sensitivity` and the estimator read)."""

    fault_expr: sp.Expr


def sensor_hypotheses(model: Model, arrs: Sequence[Arr], residuals: Sequence[Residual],
                      signature: Mapping[str, Sequence[str]],
                      units: Sequence[tuple[str, str]]
                      ) -> dict[str, tuple[str, str, list[_Shifted | None]]]:
    """Sensor-fault hypotheses the model's own faults do not cover.

    A unit (``units``: the interface's components as (fault, measured signal)) can fail in its
    measurement even where the model's fault of that unit is something else: the paper's
    ``f_w1`` is wheel 1's friction torque, entering only the wheel relation, while a
    tachometer bias or freeze corrupts every residual that reads ``varpi1`` (ARR1 *and* the
    Euler relation ARR4). Where the residuals reading the signal differ from the fault's
    signature column, a hypothesis
    ``<fault>.sensor`` is added: the measurement is ``true + delta``, so each residual reading
    it is rewritten with the signal replaced by ``signal - delta`` (derivatives alike) and its
    sensitivity to ``delta`` classified like any fault's. For sensor faults the model already
    has (gyros, UV axes: ``g1 = wx + f1``) the columns coincide and nothing is added.

    Returns:
        pseudo-fault -> (unit fault, signal, per residual the rewritten residual or ``None``).
    """
    import sympy as sp

    out: dict[str, tuple[str, str, list[_Shifted | None]]] = {}
    # a signal whose own sensor fault some unit already has (its column is exactly the
    # residuals reading the signal) gets no invented duplicate from another unit naming it
    covered = {signal for fault, signal in units if signal in model.measured
               and [signal in r.known for r in residuals]
               == [fault in signature.get(a.id, ()) for a in arrs]}
    for fault, signal in units:
        if signal not in model.measured or signal in covered:
            continue
        reading = [signal in r.known for r in residuals]
        column = [fault in signature.get(a.id, ()) for a in arrs]
        if not any(reading) or reading == column:
            continue
        pseudo = fault + SENSOR_SUFFIX
        delta = sp.Symbol(pseudo)
        shifted: list[_Shifted | None] = []
        for r, reads in zip(residuals, reading, strict=True):
            shifted.append(_Shifted(_shift_through(r, signal, delta)) if reads else None)
        out[pseudo] = (fault, signal, shifted)
    return out


def _shift_through(r: Residual, signal: str, delta: sp.Symbol) -> sp.Expr:
    """:func:`_shift` of the residual, and where ``signal`` is read by an integrated state's
    rate or an algebraic loop (not in ``expr`` itself) that state or loop unknown ``S`` stands
    as ``S*(1 + delta)``: sensitive, ``modulated``, never exonerating (a conservative
    account; ``docs/residuals.md``, algebraic loops)."""
    import sympy as sp

    e = _shift(r.expr, signal, delta)
    if getattr(r, "observer", False):
        # an observer residual (generate.py, step 8): the shift reaches it through the
        # injection too; kept as one sustained-or-transient term: modulated, never exonerating
        from spacecraft_fdi.residuals.generate import observer_functions

        return r.expr + observer_functions()[1](sp.expand(e - r.expr))
    reps: dict[sp.Expr, sp.Expr] = {}
    defs = [(n, g) for n, g in getattr(r, "states", ())] + [
        (n, f) for names, fs in getattr(r, "loops", ()) for n in names for f in fs]
    for name, body in defs:
        if signal in {str(v) for v in body.free_symbols}:
            reps[sp.Symbol(name)] = sp.Symbol(name) * (1 + delta)
    return e.xreplace(reps) if reps else e


def _shift(expr: sp.Expr, signal: str, delta: sp.Symbol) -> sp.Expr:
    """``expr`` with the measured ``signal`` replaced by ``signal - delta`` (its derivatives
    ``der^k(signal)`` by ``der^k(signal) - der^k(delta)``)."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der

    reps: dict[sp.Expr, sp.Expr] = {}
    for app in expr.atoms(der):
        name, k = derivative_order(app)
        if name == signal:
            d: sp.Expr = delta
            for _ in range(k):
                d = der(d)
            reps[app] = sp.Dummy(f"d{k}"), d
    hold = {app: dummy for app, (dummy, _d) in reps.items()}
    back = {dummy: app - d for app, (dummy, d) in reps.items()}
    e = expr.xreplace(hold).xreplace({sp.Symbol(signal): sp.Symbol(signal) - delta})
    return e.xreplace(back)


@dataclass(frozen=True)
class Derived:
    """Everything ``build_pipeline`` derives from the model and the ARRs.

    Attributes:
        model: The model (a :class:`cache.CachedModel` when it came from the cache).
        residuals: The generated residuals (on a cache hit a lazy sequence that derives them,
            with sympy, on first access: the report and calibration read them, the core not).
        bank: The compiled residual bank.
        signature: Residual id -> faults it responds to (sensor hypotheses included).
        sensitivity: (residual id, fault) -> sensitivity class.
        faults: The faults of the signature columns, model faults first.
        sensor_residuals: Sensor hypothesis -> per residual its rewritten form or ``None``
            (lazy on a cache hit, like ``residuals``).
        response: Estimator fault responses: residual id -> fault -> (class, coefficient).
        coefficients: Estimator responses whose coefficient depends on signals (``modulated``,
            ``r = c(signals) f``): residual id -> fault -> the coefficient as a program block
            state (``residuals/program.py``) over the bank's filter states
            (:func:`estimator_coefficients`).
        cache: ``hit``, ``miss`` (derived and stored) or ``off`` (derived, not stored).
    """

    model: Model
    residuals: Sequence[Residual]
    bank: ResidualBank
    signature: dict[str, tuple[str, ...]]
    sensitivity: dict[tuple[str, str], str]
    faults: tuple[str, ...]
    sensor_residuals: Mapping[str, Sequence[Any]]
    response: dict[str, dict[str, tuple[str, float]]]
    known: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    coefficients: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    reach: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Fault -> the signals its effect reaches through the model's causal structure
    (:func:`~spacecraft_fdi.detection.diagnosis.closed_loop_reach`: the consequence-aware
    diagnosis; derived with the model's equations, so stored: a warm start parses none)."""
    cache: str = "off"


class _LazyResiduals(Sequence["Residual"]):
    """The residuals of a cached derivation, generated (sympy) on first access."""

    def __init__(self, model: Model, arrs: Sequence[Arr]) -> None:
        self._model = model
        self._arrs = tuple(arrs)
        self._items: tuple[Residual, ...] | None = None

    def _load(self) -> tuple[Residual, ...]:
        if self._items is None:
            from spacecraft_fdi.residuals.generate import generate_residuals

            full = self._model.full() if isinstance(self._model, cache.CachedModel) else self._model
            self._items = generate_residuals(full, self._arrs)
        return self._items

    def __len__(self) -> int:
        return len(self._arrs)

    def __getitem__(self, i: Any) -> Any:
        return self._load()[i]

    def __iter__(self) -> Iterator[Residual]:
        return iter(self._load())


class _LazySensor(Mapping[str, Sequence[Any]]):
    """Sensor hypothesis -> rewritten residuals, derived (sympy) on first item access."""

    def __init__(self, names: Sequence[str], residuals: _LazyResiduals, arrs: Sequence[Arr],
                 signature: Mapping[str, Sequence[str]], units: Sequence[tuple[str, str]]
                 ) -> None:
        self._names = tuple(names)
        self._args = (residuals, tuple(arrs), signature, tuple(units))
        self._items: dict[str, Sequence[Any]] | None = None

    def __getitem__(self, key: str) -> Sequence[Any]:
        if key not in self._names:
            raise KeyError(key)
        if self._items is None:
            residuals, arrs, signature, units = self._args
            model = residuals._model
            full = model.full() if isinstance(model, cache.CachedModel) else model
            # the signature without the hypotheses, as when they were first derived
            base = {a: tuple(f for f in fs if f in full.faults) for a, fs in signature.items()}
            sensor = sensor_hypotheses(full, arrs, tuple(residuals), base, units)
            self._items = {p: shifted for p, (_f, _s, shifted) in sensor.items()}
        return self._items[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


def _arr_key(arrs: Sequence[Arr]) -> list[Any]:
    return [[a.id, list(a.equations), list(a.faults)] for a in arrs]


def _check_streams(model: Model, known: Mapping[str, Sequence[str]], carried: set[str],
                   where: str) -> None:
    for rid, names in known.items():
        missing = [s for s in names if s not in carried]
        if missing:
            raise ConfigError(f"{model.source}: residual {rid} reads {missing}, which no stream "
                              f"of {where} carries")


def _filter_key(spec: FilterSpec, rate_hz: float) -> dict[str, Any]:
    """The filter kinds' part of the residual cache key (``residuals/filters.py``): nothing
    for the built-in ``svf`` + ``leaky`` (the keys of existing caches stay valid); else the
    kind names and the numbers they give (a plug-in's code is not part of the package's
    version key)."""
    if (spec.kind, spec.integrator) == ("svf", "leaky"):
        return {}
    ad, bd, la, lb = filter_numbers(spec, 1.0 / float(rate_hz))
    return {"filter": [spec.kind, spec.integrator, ad.tolist(), bd.tolist(), la, lb]}


def derive_residuals(model: Model, arrs: Sequence[Arr], *, rate_hz: float, spec: FilterSpec,
                     carried: Sequence[str], units: Sequence[tuple[str, str]],
                     streams_source: str = "the interface") -> Derived:
    """Everything ``build_pipeline`` derives with sympy, from the cache when it holds it.

    Args:
        model: The model (:func:`load_model_cached` or a parsed one).
        arrs: The ARRs, in order.
        rate_hz: Evaluation rate (Hz).
        spec: Filter settings.
        carried: Model signals the streams carry (every residual's known signals must be).
        units: The interface's units as (fault, measured signal), for the sensor hypotheses.
        streams_source: The interface's name, for the error message.

    Raises:
        ConfigError: a residual reads a signal no stream carries.
        ResidualError: as generation/compilation.
    """
    arrs = tuple(arrs)
    sha = cache.model_sha256(model)
    key: dict[str, Any] | None = None
    if sha is not None:
        key = {"model_sha256": sha, "arrs": _arr_key(arrs), "rate_hz": float(rate_hz),
               "spec": [spec.cutoff_hz, spec.leak_time_s, spec.warmup_factor, spec.order],
               **_filter_key(spec, rate_hz),
               "units": [list(u) for u in units], **cache.versions()}
        hit = _from_cache(key, model, arrs, units)
        if hit is not None:
            return _checked(hit, carried, streams_source)
    # one process derives, the others wait for its entry (diskcache.exclusive)
    with diskcache.exclusive("residuals", key) if key is not None else \
            contextlib.nullcontext(False) as waited:
        hit = _from_cache(key, model, arrs, units) if waited and key is not None else None
        if hit is not None:
            return _checked(hit, carried, streams_source)
        if key is not None:
            diskcache.STATS.misses += 1
        full = model.full() if isinstance(model, cache.CachedModel) else model
        d = _derive(full, arrs, rate_hz=rate_hz, spec=spec, carried=set(carried), units=units,
                    streams_source=streams_source)
        # a fast form (derived under a command's time budget, residuals/generate.py) depends
        # on that budget: it never enters the cache, whose entries later runs take as the
        # residuals
        fast = any(getattr(r, "derivation", "symbolic") != "symbolic" for r in d.residuals)
        stored = key is not None and not fast and \
            diskcache.write_entry("residuals", key, _to_payload(d))
    diskcache.STATS.last = "miss" if stored else "off"
    return Derived(model=model, residuals=d.residuals, bank=d.bank, signature=d.signature,
                   sensitivity=d.sensitivity, faults=d.faults,
                   sensor_residuals=d.sensor_residuals, response=d.response, known=d.known,
                   reach=d.reach, coefficients=d.coefficients, cache=diskcache.STATS.last)


def _checked(d: Derived, carried: Sequence[str], streams_source: str) -> Derived:
    """``d`` after the stream check, which runs on a hit too: it depends on the interface,
    not on the derivation."""
    _check_streams(d.model, d.known, set(carried), streams_source)
    return d


def _from_cache(key: Mapping[str, Any], model: Model, arrs: tuple[Arr, ...],
                units: Sequence[tuple[str, str]]) -> Derived | None:
    """The cached derivation for ``key`` (counted a hit), or None: absent, or refused (an
    entry that does not load is deleted and derived again)."""
    hit = diskcache.read_entry("residuals", key)
    if hit is None:
        return None
    try:
        d = _from_payload(hit, model, arrs, units)
    except (KeyError, TypeError, ValueError, IndexError, ResidualError):
        diskcache.refuse_entry("residuals", key)
        return None
    diskcache.STATS.hits += 1
    diskcache.STATS.last = "hit"
    return d


def _derive(model: Model, arrs: tuple[Arr, ...], *, rate_hz: float, spec: FilterSpec,
            carried: set[str], units: Sequence[tuple[str, str]], streams_source: str
            ) -> Derived:
    """The derivation itself (sympy), as ``build_pipeline`` did it inline."""
    from spacecraft_fdi.residuals.compile import compile_residuals
    from spacecraft_fdi.residuals.generate import generate_residuals
    from spacecraft_fdi.residuals.sensitivity import fault_sensitivity

    residuals = generate_residuals(model, arrs)
    known = {r.id: tuple(r.known) for r in residuals}
    _check_streams(model, known, carried, streams_source)
    bank = compile_residuals(residuals, model.parameters, rate_hz=rate_hz, spec=spec,
                             held_inputs=model.inputs)
    signature: dict[str, tuple[str, ...]] = {}
    sensitivity: dict[tuple[str, str], str] = {}
    for a, r in zip(arrs, residuals, strict=True):
        # The signature is what the generated residual really responds to: for a non-minimal
        # equation set the cheapest residual may use a subset (and miss some of a.faults).
        fs = []
        for f in model.faults:
            cls = fault_sensitivity(r, f, faults=model.faults, parameters=model.parameters)
            if cls != "none":
                fs.append(f)
                sensitivity[(a.id, f)] = cls
        signature[a.id] = tuple(fs)
    sensor = sensor_hypotheses(model, arrs, residuals, signature, units)
    sensor_residuals = {p: shifted for p, (_f, _s, shifted) in sensor.items()}
    for pseudo, (_fault, _signal, shifted) in sensor.items():
        for a, fr in zip(arrs, shifted, strict=True):
            if fr is None:
                continue
            cls = fault_sensitivity(fr, pseudo, faults=(pseudo,), parameters=model.parameters)
            if cls != "none":
                signature[a.id] = signature[a.id] + (pseudo,)
                sensitivity[(a.id, pseudo)] = cls
    faults = tuple(f for f in (*model.faults, *sensor)
                   if any(f in fs for fs in signature.values()))
    response = estimator_responses(model, arrs, residuals, faults, sensitivity,
                                   sensor_residuals)
    coefficients = estimator_coefficients(model, arrs, residuals, faults, sensitivity,
                                          sensor_residuals, bank, response)
    from spacecraft_fdi.detection.diagnosis import closed_loop_reach

    reach = {f: tuple(sorted(v)) for f, v in closed_loop_reach(model.equations).items()}
    return Derived(model=model, residuals=residuals, bank=bank, signature=signature,
                   sensitivity=sensitivity, faults=faults, sensor_residuals=sensor_residuals,
                   response=response, known=known, reach=reach, coefficients=coefficients)


def estimator_responses(model: Model, arrs: Sequence[Arr], residuals: Sequence[Residual],
                        faults: Sequence[str], sensitivity: Mapping[tuple[str, str], str],
                        sensor_residuals: Mapping[str, Sequence[Any]]
                        ) -> dict[str, dict[str, tuple[str, float]]]:
    """Residual id -> fault -> (class, coefficient) for the fault-size estimator
    (``fdi/estimation.py``): the direct, derivative or integral responses
    (``Pipeline.make_estimator``)."""
    from spacecraft_fdi.residuals.sensitivity import fault_coefficients

    params = dict(model.parameters)
    resp: dict[str, dict[str, tuple[str, float]]] = {}
    for i, (a, r) in enumerate(zip(arrs, residuals, strict=True)):
        for f in faults:
            cls = sensitivity.get((a.id, f))
            if cls not in ESTIMABLE:
                continue
            if f in sensor_residuals:
                c = fault_coefficients(sensor_residuals[f][i], f, faults=(f,),
                                       parameters=params, cls=cls)
            else:
                c = fault_coefficients(r, f, faults=model.faults, parameters=params, cls=cls)
            if c is not None:
                resp.setdefault(a.id, {})[f] = (cls, c)
    return resp


def estimator_coefficients(model: Model, arrs: Sequence[Arr], residuals: Sequence[Residual],
                           faults: Sequence[str], sensitivity: Mapping[tuple[str, str], str],
                           sensor_residuals: Mapping[str, Sequence[Any]], bank: ResidualBank,
                           response: Mapping[str, Mapping[str, Any]]
                           ) -> dict[str, dict[str, Any]]:
    """Residual id -> fault -> the coefficient ``c(signals)`` of a ``modulated`` response
    ``r = c(signals) f`` (``residuals/sensitivity.signal_coefficient``), as the state of a
    program block (``residuals/program.py``, mode ``math``) whose inputs are the bank's
    filter states (``NAME__dK``, :attr:`ResidualStream.filtered` order): the fault-size
    estimator evaluates it per tick on the very signals the residual reads
    (``fdi/estimation.py``, which prefers a constant-coefficient response). Each derivation
    runs within the session's ``sensitivity_s`` (``spacecraft_fdi/budget.py``); one that runs
    out is left out, noted."""
    import sympy as sp

    from spacecraft_fdi import budget
    from spacecraft_fdi.model.expr import der
    from spacecraft_fdi.residuals import program
    from spacecraft_fdi.residuals.sensitivity import signal_coefficient

    params = dict(model.parameters)
    n = bank.order
    inputs = [sp.Symbol(f"{s}__d{k}") for s in bank.signals for k in range(n)]
    index = {s: j for j, s in enumerate(bank.signals)}
    ses = budget.current()
    out: dict[str, dict[str, Any]] = {}
    for i, (a, r) in enumerate(zip(arrs, residuals, strict=True)):
        for f in faults:
            if sensitivity.get((a.id, f)) != "modulated":
                continue
            form = sensor_residuals[f][i] if f in sensor_residuals else r
            if form is None:
                continue
            fs = (f,) if f in sensor_residuals else model.faults
            ok, c = budget.attempt(ses.limit(ses.budget.sensitivity_s),
                                   f"{a.id}: coefficient of {f}", signal_coefficient, form, f,
                                   faults=fs, parameters=params)
            if not ok:
                ses.note(f"{a.id}: coefficient of {f} out of time: no estimate through it")
                continue
            if c is None:
                continue
            assert isinstance(c, sp.Expr)
            reps: dict[Any, Any] = {}
            for app in c.atoms(der):
                name, k = derivative_order(app)
                if name not in index or k >= n:
                    reps = {}
                    break
                reps[app] = sp.Symbol(f"{name}__d{k}")
            else:
                e = c.xreplace(reps)
                plain = {s: sp.Symbol(f"{s}__d0") for s in map(str, e.free_symbols)
                         if s in index}
                e = e.xreplace({sp.Symbol(k): v for k, v in plain.items()})
                if not set(e.free_symbols) <= set(inputs):
                    continue
                try:
                    blk = program.from_sympy(f"{a.id}:{f}:coefficient", "math", inputs, e)
                    program.build(blk)
                except (program.ProgramError, SyntaxError, TypeError, ValueError):
                    continue
                out.setdefault(a.id, {})[f] = blk.to_state()
    return out


def _to_payload(d: Derived) -> dict[str, Any]:
    return {
        "known": {k: list(v) for k, v in d.known.items()},
        "reach": {k: list(v) for k, v in d.reach.items()},
        "bank": d.bank.to_state(),
        "signature": {k: list(v) for k, v in d.signature.items()},
        "sensitivity": [[r, f, c] for (r, f), c in d.sensitivity.items()],
        "faults": list(d.faults),
        "sensor": list(d.sensor_residuals),
        "response": {r: {f: [cls, float(c)] for f, (cls, c) in fs.items()}
                     for r, fs in d.response.items()},
        "coefficients": {r: dict(fs) for r, fs in d.coefficients.items()},
    }


def _from_payload(p: Mapping[str, Any], model: Model, arrs: tuple[Arr, ...],
                  units: Sequence[tuple[str, str]]) -> Derived:
    bank = ResidualBank.from_state(p["bank"])
    if bank.ids != tuple(a.id for a in arrs):
        raise ValueError("residual ids differ from the ARRs")
    signature = {str(k): tuple(str(f) for f in v) for k, v in p["signature"].items()}
    sensitivity = {(str(r), str(f)): str(c) for r, f, c in p["sensitivity"]}
    response = {str(r): {str(f): (str(cls), float(c)) for f, (cls, c) in fs.items()}
                for r, fs in p["response"].items()}
    residuals = _LazyResiduals(model, arrs)
    sensor = _LazySensor([str(s) for s in p["sensor"]], residuals, arrs, signature, units)
    known = {str(k): tuple(str(s) for s in v) for k, v in p["known"].items()}
    reach = {str(k): tuple(str(s) for s in v) for k, v in p["reach"].items()}
    from spacecraft_fdi.residuals import program

    coefficients: dict[str, dict[str, Any]] = {}
    for r, fs in p["coefficients"].items():
        for f, st in fs.items():
            program.build(program.Block.from_state(st))     # validated: else the entry is bad
            coefficients.setdefault(str(r), {})[str(f)] = st
    return Derived(model=model, residuals=residuals, bank=bank, signature=signature,
                   sensitivity=sensitivity, faults=tuple(str(f) for f in p["faults"]),
                   sensor_residuals=sensor, response=response, known=known, reach=reach,
                   coefficients=coefficients, cache="hit")
