# SPDX-License-Identifier: Apache-2.0
"""A simulation result as an interface's stream samples and per-component ground truth.

:func:`stream_samples` is what the bag writer (``spacecraft_fdi/bag/modelbag.py``) and
``FdiCore.ingest`` consume: every stream of the interface sampled at the simulator's stamps,
its values in the stream's channel order. :func:`component_truth` is the ground truth keyed by
the interface's components (``active`` flag and fault value per sample), what ``/truth/faults``
carries. :func:`run_model_scenario` loads, compiles and simulates in one call.

Example:
    >>> from spacecraft_fdi.interface import interface_from_dict
    >>> from spacecraft_fdi.model import model_from_dict
    >>> from spacecraft_fdi.modelsim import compile_model, model_scenario_from_dict, simulate
    >>> m = model_from_dict({"name": "pair", "signals": {"unknown": ["x"],
    ...     "measured": ["y1", "y2"], "inputs": ["u"]}, "faults": ["f1"], "equations": [
    ...     {"id": "E1", "lhs": "x", "expr": "der(x) = u"},
    ...     {"id": "E2", "lhs": "y1", "expr": "y1 = x + f1"},
    ...     {"id": "E3", "lhs": "y2", "expr": "y2 = 2*x"}]})
    >>> iface = interface_from_dict({"name": "pair", "model": "pair", "streams": {
    ...     "sensors": {"topic": "/sensors", "type": "geometry_msgs/msg/Vector3Stamped",
    ...                 "fields": {"y2": "vector.x", "y1": "vector.y"}},
    ...     "command": {"topic": "/cmd", "type": "std_msgs/msg/Float64", "fields": {"u": "data"}}},
    ...     "components": {"sensor1": {"fault": "f1", "signal": "y1"}}})
    >>> sc = model_scenario_from_dict({"duration": 1.0, "rate_hz": 10.0, "inputs": {"u": 1.0},
    ...     "faults": [{"fault": "f1", "type": "bias", "start": 0.5, "magnitude": 0.1}]})
    >>> result = simulate(compile_model(m), sc)
    >>> stamps, values = stream_samples(result, iface)["sensors"]
    >>> stamps.shape, values.shape, values[2].round(6).tolist()
    ((10,), (10, 2), [0.4, 0.2])
    >>> truth = component_truth(result, iface)["sensor1"]
    >>> int(truth.active.sum()), float(truth.value[-1])
    (5, 0.1)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spacecraft_fdi.contract import Interface
from spacecraft_fdi.errors import InterfaceError
from spacecraft_fdi.modelsim.compile import CompiledModel, FloatArray, compile_model
from spacecraft_fdi.modelsim.integrate import BoolArray, IntArray, SimResult, simulate
from spacecraft_fdi.modelsim.scenario import ModelScenario, load_model_scenario


@dataclass(frozen=True)
class ComponentTruth:
    """Ground truth of one component per sample.

    Attributes:
        fault: The component's model fault.
        active: Whether a scenario fault acts on it.
        value: The fault symbol's value (its unit).
    """

    fault: str
    active: BoolArray
    value: FloatArray


def stream_decimation(result: SimResult, interface: Interface, stream_name: str) -> int:
    """Every how many samples of the simulator's grid the stream ``stream_name`` publishes: 1
    without a ``rate_hz``, else ``round(1e9/rate_hz) / period_ns``, which must be a whole
    number (a 1 Hz thermistor beside a 10 Hz grid: 10).

    Raises:
        InterfaceError: the stream's period is not a whole multiple of the grid's (the
            message names the stream, both rates, and what to change).
    """
    stream = interface.stream(stream_name)
    base = result.period_ns or (int(result.stamps_ns[1] - result.stamps_ns[0])
                                if len(result.stamps_ns) > 1 else 0)
    if stream.rate_hz is None or base <= 0:
        return 1
    period = round(1e9 / stream.rate_hz)
    d = period // base
    if d < 1 or d * base != period:
        raise InterfaceError(
            f"{interface.source}: streams.{stream.name}.rate_hz: {stream.rate_hz:g} Hz is not "
            f"the simulation's rate ({1e9 / base:g} Hz, the scenario's rate_hz) divided by a "
            f"whole number; the simulator samples every stream on the scenario's grid (raise "
            f"the scenario's rate_hz to a multiple of every stream's)")
    return d


def stream_samples(result: SimResult, interface: Interface
                   ) -> dict[str, tuple[IntArray, FloatArray]]:
    """``{stream: (stamps_ns [n], values [n, width])}`` for every stream of ``interface``.

    Each stream at its own interface ``rate_hz`` (:func:`stream_decimation`: every d-th
    sample of the grid, stamps on the stream's own grid ``k * round(1e9/rate_hz)``), without
    the samples a ``dropout`` removed from all of its signals (NaN for a signal that dropped
    out alone).

    Raises:
        InterfaceError: a stream carries a signal the simulated model does not produce (not a
            measured or input signal at the simulated level), or a rate the grid cannot give.
    """
    out: dict[str, tuple[IntArray, FloatArray]] = {}
    n = len(result.stamps_ns)
    none = np.zeros(n, dtype=bool)
    for stream in interface.streams:
        cols = []
        gone = []
        for signal in stream.signals:
            if signal not in result.signals:
                raise InterfaceError(
                    f"{interface.source}: streams.{stream.name}.fields.{signal}: the simulated "
                    f"model {result.model} (level '{result.level}') has no measured or input "
                    f"signal '{signal}' (it has: {', '.join(result.signals)})")
            cols.append(result.signals[signal])
            gone.append(result.dropped.get(signal, none))
        d = stream_decimation(result, interface, stream.name)
        values = np.column_stack(cols) if cols else np.zeros((n, 0))
        stamps = result.stamps_ns
        if gone and any(g.any() for g in gone):
            lost = np.column_stack(gone)
            values = np.where(lost, np.nan, values)
            keep = ~lost.all(axis=1)
        else:
            keep = np.ones(n, dtype=bool)
        if d > 1:
            grid = np.zeros(n, dtype=bool)
            grid[::d] = True
            keep = keep & grid
        if not keep.all():
            stamps, values = stamps[keep], values[keep]
        out[stream.name] = (stamps, values)
    return out


def component_truth(result: SimResult, interface: Interface) -> dict[str, ComponentTruth]:
    """Component -> :class:`ComponentTruth`, in ``interface.components`` order.

    A component whose fault the simulated level does not have is never active (value 0). A
    ``signal:``-target fault on the component's signal makes it active too, its value then
    adding what the fault changed the reading by.
    """
    n = len(result.stamps_ns)
    out: dict[str, ComponentTruth] = {}
    for comp in interface.components:
        if comp.fault in result.faults:
            active, value = result.active[comp.fault], result.faults[comp.fault]
        else:
            active, value = np.zeros(n, dtype=bool), np.zeros(n)
        if comp.signal is not None and comp.signal in result.signal_active:
            active = active | result.signal_active[comp.signal]
            value = value + result.signal_faults[comp.signal]
        out[comp.name] = ComponentTruth(comp.fault, active, value)
    return out


def run_model_scenario(model: str | Path | None, scenario: str | Path | ModelScenario, *,
                       seed: int | None = None, duration: float | None = None,
                       level: str | None = None) -> SimResult:
    """Load the model (``None``: the packaged one) and the scenario, restrict the model to the
    scenario's level (``level`` overrides it; else the model's default), compile, simulate.

    Raises:
        ModelError: bad model file, unknown level, a model outside the supported class.
        ScenarioError: bad scenario file or one that does not fit the model.
    """
    sc, system = compiled_for(model, scenario, level=level)
    return simulate(system, sc, seed=seed, duration=duration)


def _scenario(scenario: str | Path | ModelScenario) -> ModelScenario:
    return scenario if isinstance(scenario, ModelScenario) else load_model_scenario(scenario)


def compiled_for(model: str | Path | None, scenario: str | Path | ModelScenario, *,
                 level: str | None = None) -> tuple[ModelScenario, CompiledModel]:
    """The scenario and the model compiled at its level (as :func:`run_model_scenario`)."""
    sc = _scenario(scenario)
    return sc, _compiled(model, sc, level)


def _compiled(model: str | Path | None, sc: ModelScenario, level: str | None) -> CompiledModel:
    from spacecraft_fdi.model import load_model

    return compile_model(load_model(model).restrict(level if level is not None else sc.level))
