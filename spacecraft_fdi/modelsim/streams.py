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


def stream_samples(result: SimResult, interface: Interface
                   ) -> dict[str, tuple[IntArray, FloatArray]]:
    """``{stream: (stamps_ns [n], values [n, width])}`` for every stream of ``interface``.

    Raises:
        InterfaceError: a stream carries a signal the simulated model does not produce (not a
            measured or input signal at the simulated level).
    """
    out: dict[str, tuple[IntArray, FloatArray]] = {}
    for stream in interface.streams:
        cols = []
        for signal in stream.signals:
            if signal not in result.signals:
                raise InterfaceError(
                    f"{interface.source}: streams.{stream.name}.fields.{signal}: the simulated "
                    f"model {result.model} (level '{result.level}') has no measured or input "
                    f"signal '{signal}' (it has: {', '.join(result.signals)})")
            cols.append(result.signals[signal])
        values = np.column_stack(cols) if cols else np.zeros((len(result.stamps_ns), 0))
        out[stream.name] = (result.stamps_ns, values)
    return out


def component_truth(result: SimResult, interface: Interface) -> dict[str, ComponentTruth]:
    """Component -> :class:`ComponentTruth`, in ``interface.components`` order.

    A component whose fault the simulated level does not have is never active (value 0).
    """
    n = len(result.stamps_ns)
    out: dict[str, ComponentTruth] = {}
    for comp in interface.components:
        if comp.fault in result.faults:
            out[comp.name] = ComponentTruth(comp.fault, result.active[comp.fault],
                                            result.faults[comp.fault])
        else:
            out[comp.name] = ComponentTruth(comp.fault, np.zeros(n, dtype=bool), np.zeros(n))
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
