# SPDX-License-Identifier: Apache-2.0
"""The model-driven simulator: any model of the supported class, integrated from its file.

``compile.py`` turns a model (``spacecraft_fdi.model``) into a compiled right-hand side and
outputs, ``scenario.py`` reads scenario files for it (inputs as profiles, sensor noise, faults
on the model's fault symbols), ``integrate.py`` runs the fixed-step RK4 on the sample grid and
returns a :class:`SimResult`, ``streams.py`` groups a result into an interface's stream samples
and per-component truth. ROS-free; the bag writer is ``spacecraft_fdi/bag/modelbag.py``.
Reference: ``docs/simulator.md``, section "Model-driven simulator". The probe's dedicated
closed-loop simulator is ``spacecraft_fdi.sim``.
"""

from spacecraft_fdi.modelsim.compile import CompiledModel, compile_model
from spacecraft_fdi.modelsim.integrate import SimResult, simulate
from spacecraft_fdi.modelsim.scenario import (
    FAULT_TYPES,
    PROFILES,
    FaultSpec,
    ModelScenario,
    Profile,
    check_scenario,
    load_model_scenario,
    model_scenario_from_dict,
)
from spacecraft_fdi.modelsim.streams import (
    ComponentTruth,
    compiled_for,
    component_truth,
    run_model_scenario,
    stream_samples,
)

__all__ = ["FAULT_TYPES", "PROFILES", "CompiledModel", "ComponentTruth", "FaultSpec",
           "ModelScenario", "Profile", "SimResult", "check_scenario", "compile_model",
           "compiled_for", "component_truth", "load_model_scenario", "model_scenario_from_dict",
           "run_model_scenario", "simulate", "stream_samples"]
