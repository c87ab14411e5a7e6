# SPDX-License-Identifier: Apache-2.0
"""Spacecraft simulator (no ROS): dynamics, flight software, sensors, faults, scenarios.

Example:
    >>> from spacecraft_fdi.sim import load_sim_config, load_scenario, simulate
    >>> result = simulate(load_sim_config(), load_scenario("case5"), duration=5.0)
    >>> result.streams["gyro"].values.shape
    (50, 3)
"""

from spacecraft_fdi.sim.config import SensorNoise, SimConfig, load_sim_config
from spacecraft_fdi.sim.scenario import FAULT_TYPES, Fault, Scenario, load_scenario
from spacecraft_fdi.sim.simulator import (
    SENSOR_STREAMS,
    TRUTH_STREAMS,
    Sample,
    SimResult,
    Simulator,
    StreamData,
    simulate,
)

__all__ = [
    "FAULT_TYPES",
    "SENSOR_STREAMS",
    "TRUTH_STREAMS",
    "Fault",
    "Sample",
    "Scenario",
    "SensorNoise",
    "SimConfig",
    "SimResult",
    "Simulator",
    "StreamData",
    "load_scenario",
    "load_sim_config",
    "simulate",
]
