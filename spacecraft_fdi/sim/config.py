# SPDX-License-Identifier: Apache-2.0
"""Simulator configuration: ``config/sim.yaml`` -> :class:`SimConfig`.

The physical and flight-software constants come from the model file the configuration names
(``model:``), never from here: :attr:`SimConfig.params` is the model's ``parameters`` mapping.

Example:
    >>> cfg = load_sim_config()
    >>> cfg.rates["gyro"], cfg.params["Ix"]
    (10.0, 1200.0)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

from spacecraft_fdi.errors import ScenarioError
from spacecraft_fdi.model.loader import read_yaml, strip_lines
from spacecraft_fdi.resources import config_path

RATE_KEYS = ("gyro", "uv_sensor", "wheels", "control", "truth", "truth_faults")
"""Keys of ``rates:`` (Hz)."""

REQUIRED_PARAMETERS = ("Ix", "Iy", "Iz", "w0", "J1", "J2", "J3", "K_phi", "K_theta", "K_psi",
                       "KPx", "KPy", "KPz", "KIx", "KIy", "KIz", "KDx", "KDy", "KDz")
"""Model parameters the simulator needs."""

MAX_RATE_HZ = 10_000.0
"""Highest sample rate accepted in ``rates:``, Hz (a typo such as 1e9 Hz would fill memory)."""

MIN_INTEGRATION_STEP_S = 1.0e-5
"""Smallest ``integration_step`` accepted, s (1e-300 would never finish)."""

_TOP = {"model", "start_time", "rates", "integration_step", "wheel_torque_limit",
        "wheel_gyroscopic_coupling", "disturbance_torque", "gyro", "uv_sensor", "wheels", "initial"}


@dataclass(frozen=True)
class SensorNoise:
    """Noise model of one sensor kind.

    Attributes:
        sigma: White-noise standard deviation per sample (signal units: rad/s or rad).
        bias: Constant bias per axis (signal units).
        quantization: Output LSB (0 = no quantisation).
    """

    sigma: float
    bias: tuple[float, ...]
    quantization: float = 0.0


@dataclass(frozen=True)
class SimConfig:
    """Everything the simulator needs besides the scenario.

    Attributes:
        path: The file it was loaded from.
        model_path: The model file the parameters come from.
        params: Model parameters (SI): inertias, w0, estimator and PID gains.
        start_time: Stamp of the first sample, s.
        rates: Sample rate per stream (``gyro``, ``uv_sensor``, ``wheels``, ``control``,
            ``truth``, ``truth_faults``), Hz.
        integration_step: Largest RK4 step, s.
        wheel_torque_limit: Motor torque limit, N·m (the controller clips its command to it).
        wheel_gyroscopic_coupling: Add ``w x h`` to the Euler equations (not in the model).
        disturbance_torque: Constant external body torque, N·m.
        gyro: Gyro noise (sigma per sample derived from the ARW and the gyro rate).
        uv_sensor: UV sensor noise (rad).
        wheels: Tachometer noise (rad/s).
        initial_rate: Initial body rate wx, wy, wz, rad/s.
        initial_attitude: Initial small-angle attitude phi, theta, psi, rad.
        initial_wheel_speed: Initial wheel speeds varpi1..3, rad/s.
        initial_estimate: Initial phi_hat, theta_hat, psi_hat, rad.
        initial_integrator: Initial eta_x,y,z (rad·s), or ``None`` for trim (u = 0 at start).
    """

    path: Path | None
    model_path: Path
    params: Mapping[str, float] = field(repr=False)
    start_time: float
    rates: Mapping[str, float]
    integration_step: float
    wheel_torque_limit: float
    wheel_gyroscopic_coupling: bool
    disturbance_torque: tuple[float, float, float]
    gyro: SensorNoise
    uv_sensor: SensorNoise
    wheels: SensorNoise
    initial_rate: tuple[float, float, float]
    initial_attitude: tuple[float, float, float]
    initial_wheel_speed: tuple[float, float, float]
    initial_estimate: tuple[float, float, float]
    initial_integrator: tuple[float, float, float] | None

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))
        object.__setattr__(self, "rates", MappingProxyType(dict(self.rates)))

    def noise_free(self) -> SimConfig:
        """Return a copy without sensor noise, bias or quantisation (for equation checks)."""
        def clean(s: SensorNoise) -> SensorNoise:
            return SensorNoise(0.0, tuple(0.0 for _ in s.bias), 0.0)

        return replace(self, gyro=clean(self.gyro), uv_sensor=clean(self.uv_sensor),
                       wheels=clean(self.wheels))

    def with_params(self, **params: float) -> SimConfig:
        """Return a copy with some model parameters replaced (e.g. ``KPx=0.0``)."""
        merged = dict(self.params)
        for name, value in params.items():
            if name not in merged:
                raise ScenarioError(f"{self.model_path}: no parameter '{name}'")
            merged[name] = float(value)
        return replace(self, params=merged)


def load_sim_config(path: str | Path | None = None) -> SimConfig:
    """Load a simulator configuration; ``None`` loads the packaged ``config/sim.yaml``.

    Raises:
        ScenarioError: unreadable file, unknown or missing key, bad value (names file and field),
            or a model file that lacks a parameter the simulator needs.
    """
    # the model's parameters only: from the residual cache's summary of these exact bytes
    # when it has one (parsed and validated before), so a process that only simulates
    # (sim_node) neither imports sympy nor parses the equations; else parsed (load_model)
    from spacecraft_fdi.errors import ModelError
    from spacecraft_fdi.residuals.cache import load_model_cached as load_model

    file = config_path("sim.yaml") if path is None else Path(path)
    data = strip_lines(read_yaml(file, error=ScenarioError))
    src = str(file)
    if not isinstance(data, dict):
        raise ScenarioError(f"{src}: a simulator configuration must be a mapping")
    bad = set(data) - _TOP
    if bad:
        raise ScenarioError(f"{src}: unknown key(s) {sorted(bad)} "
                            f"(allowed: {', '.join(sorted(_TOP))})")
    for key in ("model", "rates", "gyro", "uv_sensor", "wheels", "initial"):
        if key not in data:
            raise ScenarioError(f"{src}: missing key '{key}'")
    model_file = Path(str(data["model"]))
    if not model_file.is_absolute():
        model_file = file.parent / model_file
    try:
        model = load_model(model_file)
    except ModelError as exc:
        raise ScenarioError(f"{src}: field 'model': {exc}") from None
    missing = [p for p in REQUIRED_PARAMETERS if p not in model.parameters]
    if missing:
        raise ScenarioError(f"{src}: field 'model': {model_file} lacks parameter(s) {missing}")

    rates_raw = _mapping(data["rates"], "rates", src)
    rates = {}
    for key in RATE_KEYS:
        default = 1.0 if key == "truth_faults" else 10.0
        rates[key] = _positive(rates_raw.get(key, default), f"rates.{key}", src)
        if rates[key] > MAX_RATE_HZ:
            raise ScenarioError(f"{src}: field 'rates.{key}' must be <= {MAX_RATE_HZ:g} Hz, got "
                                f"{rates[key]:g}")
    bad = set(rates_raw) - set(RATE_KEYS)
    if bad:
        raise ScenarioError(f"{src}: field 'rates': unknown stream(s) {sorted(bad)}")

    gyro_raw = _mapping(data["gyro"], "gyro", src)
    arw = _nonneg(gyro_raw.get("arw", 0.0), "gyro.arw", src)
    gyro = SensorNoise(arw * math.sqrt(rates["gyro"]),
                       _vector(gyro_raw.get("bias", [0.0, 0.0, 0.0]), 3, "gyro.bias", src),
                       _nonneg(gyro_raw.get("quantization", 0.0), "gyro.quantization", src))
    uv_raw = _mapping(data["uv_sensor"], "uv_sensor", src)
    uv = SensorNoise(_nonneg(uv_raw.get("noise", 0.0), "uv_sensor.noise", src),
                     _vector(uv_raw.get("bias", [0.0, 0.0]), 2, "uv_sensor.bias", src),
                     _nonneg(uv_raw.get("quantization", 0.0), "uv_sensor.quantization", src))
    wh_raw = _mapping(data["wheels"], "wheels", src)
    wheels = SensorNoise(_nonneg(wh_raw.get("noise", 0.0), "wheels.noise", src),
                         _vector(wh_raw.get("bias", [0.0, 0.0, 0.0]), 3, "wheels.bias", src),
                         _nonneg(wh_raw.get("quantization", 0.0), "wheels.quantization", src))
    init = _mapping(data["initial"], "initial", src)
    integ = init.get("integrator", "trim")
    coupling = data.get("wheel_gyroscopic_coupling", False)
    if not isinstance(coupling, bool):
        raise ScenarioError(f"{src}: field 'wheel_gyroscopic_coupling' must be true or false")
    return SimConfig(
        path=file,
        model_path=model_file,
        params=dict(model.parameters),
        start_time=_finite(data.get("start_time", 0.0), "start_time", src),
        rates=rates,
        integration_step=_step(data.get("integration_step", 0.02), src),
        wheel_torque_limit=_positive(data.get("wheel_torque_limit", 0.2), "wheel_torque_limit",
                                     src),
        wheel_gyroscopic_coupling=coupling,
        disturbance_torque=_vector(data.get("disturbance_torque", [0.0, 0.0, 0.0]), 3,
                                   "disturbance_torque", src),
        gyro=gyro,
        uv_sensor=uv,
        wheels=wheels,
        initial_rate=_vector(init.get("angular_velocity", [0.0, 0.0, 0.0]), 3,
                             "initial.angular_velocity", src),
        initial_attitude=_vector(init.get("attitude", [0.0, 0.0, 0.0]), 3, "initial.attitude", src),
        initial_wheel_speed=_vector(init.get("wheel_speed", [0.0, 0.0, 0.0]), 3,
                                    "initial.wheel_speed", src),
        initial_estimate=_vector(init.get("estimate", [0.0, 0.0, 0.0]), 3, "initial.estimate", src),
        initial_integrator=(None if integ == "trim"
                            else _vector(integ, 3, "initial.integrator", src)),
    )


def _mapping(value: Any, what: str, src: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ScenarioError(f"{src}: field '{what}' must be a mapping")
    return value


def _finite(value: Any, what: str, src: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{src}: field '{what}' must be a finite number, got {value!r}")
    return float(value)


def _positive(value: Any, what: str, src: str) -> float:
    v = _finite(value, what, src)
    if v <= 0.0:
        raise ScenarioError(f"{src}: field '{what}' must be > 0, got {value!r}")
    return v


def _step(value: Any, src: str) -> float:
    v = _positive(value, "integration_step", src)
    if v < MIN_INTEGRATION_STEP_S:
        raise ScenarioError(f"{src}: field 'integration_step' must be >= "
                            f"{MIN_INTEGRATION_STEP_S:g} s, got {value!r}")
    return v


def _nonneg(value: Any, what: str, src: str) -> float:
    v = _finite(value, what, src)
    if v < 0.0:
        raise ScenarioError(f"{src}: field '{what}' must be >= 0, got {value!r}")
    return v


def _vector(value: Any, n: int, what: str, src: str) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ScenarioError(f"{src}: field '{what}' must be a list of {n} numbers, got {value!r}")
    return tuple(_finite(v, f"{what}[{i}]", src) for i, v in enumerate(value))
