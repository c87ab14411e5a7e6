# SPDX-License-Identifier: Apache-2.0
"""The probe simulator's own names: the streams it emits, its units and its wheel joints.

This is the one place outside the packaged config where the probe's signal, stream, joint and
component names are written: the simulator in this subpackage is the probe's dedicated
closed-loop simulator (dynamics, estimator, controller), so it knows what it produces. Every
other module reads names from an interface file (``config/interfaces/NAME.yaml``);
``test/interface/test_interface_files.py`` checks that these agree with
``config/interfaces/deep_space_probe.yaml``.
"""

from __future__ import annotations

from types import MappingProxyType

STREAMS: MappingProxyType[str, tuple[str, ...]] = MappingProxyType({
    "gyro": ("g1", "g2", "g3"),            # rad/s
    "uv_sensor": ("phi_u", "theta_u"),     # rad
    "wheels": ("varpi1", "varpi2", "varpi3"),  # rad/s
    "torque_cmd": ("ux", "uy", "uz"),      # N*m
})
"""Stream name -> model signal names carried, in sample order."""

WHEEL_JOINTS: tuple[str, ...] = ("wheel1", "wheel2", "wheel3")
"""JointState names of the wheels (truth topic ``/truth/wheels``), in STREAMS['wheels'] order."""

COMPONENTS: MappingProxyType[str, tuple[str, str]] = MappingProxyType({
    "gyro1": ("f1", "g1"),
    "gyro2": ("f2", "g2"),
    "gyro3": ("f3", "g3"),
    "uv_x": ("f_phi", "phi_u"),
    "uv_y": ("f_theta", "theta_u"),
    "wheel1": ("f_w1", "varpi1"),
    "wheel2": ("f_w2", "varpi2"),
    "wheel3": ("f_w3", "varpi3"),
})
"""Component (scenario target) -> (model fault, measured signal)."""


def message_extras(gyro_sigma: float) -> dict[str, dict[str, float]]:
    """Stream -> field path -> value the probe's simulator writes beside the samples: the Imu
    ``angular_velocity_covariance`` diagonal = the configured white noise per sample, sigma^2
    in rad^2/s^2 (sigma = ARW * sqrt(gyro rate), ``sim/config.py``)."""
    var = float(gyro_sigma) ** 2
    return {"gyro": {f"angular_velocity_covariance[{i}]": var for i in (0, 4, 8)}}


SENSOR_UNITS: MappingProxyType[str, str] = MappingProxyType({
    "gyro": "rad/s", "uv_sensor": "rad", "wheels": "rad/s"})
"""Sensor (simulator configuration section) -> unit of its noise and bias."""


TRUTH_OF: MappingProxyType[str, tuple[str, int]] = MappingProxyType({
    "g1": ("truth_angular_velocity", 0), "g2": ("truth_angular_velocity", 1),
    "g3": ("truth_angular_velocity", 2),
    "phi_u": ("truth_attitude", 0), "theta_u": ("truth_attitude", 1),
    "varpi1": ("truth_wheels", 0), "varpi2": ("truth_wheels", 1), "varpi3": ("truth_wheels", 2),
})
"""Measured signal -> (truth stream, index) of the true quantity it measures (``g1`` measures
``wx``): what an accommodated (reconstructed) signal is compared with
(``bench/bench_accommodation.py``)."""
