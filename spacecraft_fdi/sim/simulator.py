# SPDX-License-Identifier: Apache-2.0
"""The closed-loop spacecraft simulator: plant, flight software, sensors, fault injection.

Plant (state wx wy wz, phi theta psi, hx hy hz) follows the model equations exactly:

* C12-C14 Euler equations with wheel momentum, ``I*dw/dt + (w x I w) = -dh/dt (+ d)``, with
  the optional ``- w x h`` term (``wheel_gyroscopic_coupling``, off by default because the
  model omits it) and an optional constant external torque ``d``;
* C15-C17 small-angle kinematics about the frame rotating at w0 (the simulator integrates the
  model's own kinematics: the outputs are exactly the model's phi, theta, psi);
* C18-C23 wheels: ``J_i*dvarpi_i/dt = tau_i`` with the applied wheel torque
  ``tau = sat(-u + friction, +-limit)``, ``h_i = J_i*varpi_i``.

Integration: RK4 with steps of at most ``integration_step`` between sample instants; ``u``
is held (zero-order hold) over a control period.

Flight software at the control rate (forward Euler, using the samples of this cycle): the
estimator C6-C8, the integrators C9a-C11a and the PID C9-C11; the command is clipped to the
wheel torque limit (conditional integration as anti-windup: an axis whose command clips does
not integrate that cycle). The published ``/torque_cmd`` is this command ``u``.

Sensors (sampled at their own rates on a common ns grid): gyros ``g = w + bias + noise``,
UV ``phi_u = phi + noise``, ``theta_u = theta + noise``, tachometers ``varpi + noise``; then
optional quantisation; then the scenario's faults. Dropout: no sample; when only some axes of
a stream drop out, the message carries NaN for them. The flight software holds the last value
it received.

Determinism: one numpy Generator per noise source, spawned from ``SeedSequence(seed)``.

Reconfiguration (FDIR's recovery, issue 27; ``docs/recovery.md``): :meth:`Simulator.reconfigure`
queues a recovery action (``exclude_sensor``, ``switch_unit``, ``safe_mode``, ``command``) that
the flight software applies at its next control cycle (sim_node calls it for each action it
receives on ``fdi/actions``). An excluded gyro is dropped from the rate estimate: its axis rate
is taken from the momentum balance instead, ``w_i = (H_i - J_i*varpi_i)/I_i`` with the
tachometer reading and the total momentum ``H_i = I_i*g_i + J_i*varpi_i`` of the last control
cycle at least 0.5 s before the action's ``since_s`` (the alarm episode's start: before the
fault; the gyroscopic terms are neglected). An excluded UV channel no longer corrects the
attitude estimate (its gains ``K`` act as 0). ``switch_unit`` of a wheel hands its axis to a
cold-redundant wheel of the same axis (idealised: it takes over the wheel's momentum), so the
switched wheel's friction no longer acts. An excluded tachometer, ``safe_mode`` and
``command`` are recorded only (``Simulator.reconfigurations``).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from spacecraft_fdi import native
from spacecraft_fdi.errors import ScenarioError
from spacecraft_fdi.sim.config import SimConfig
from spacecraft_fdi.sim.names import COMPONENTS, STREAMS
from spacecraft_fdi.sim.scenario import Fault, Scenario

SENSOR_STREAMS: tuple[str, ...] = ("gyro", "uv_sensor", "wheels", "torque_cmd")
"""Published streams, in the order emitted at one instant (values as ``sim.names.STREAMS``)."""

TRUTH_STREAMS: dict[str, tuple[str, ...]] = {
    "truth_angular_velocity": ("wx", "wy", "wz"),
    "truth_attitude": ("phi", "theta", "psi"),
    "truth_wheels": ("varpi1", "varpi2", "varpi3", "tau1", "tau2", "tau3"),
    "truth_faults": (tuple(f"active_{c}" for c in COMPONENTS)
                     + tuple(f"dev_{c}" for c in COMPONENTS)),
}
"""Ground-truth streams and their values: body rate (rad/s), small-angle attitude (rad), true
wheel speeds (rad/s) and applied wheel torques (N·m), and per component (``sim.names.COMPONENTS``
order) 1.0/0.0 fault-active flags then the deviation the fault adds to the component's output
(sensor units; for ``friction`` the added torque, N·m)."""

_CHANNELS: dict[str, tuple[str, int]] = {
    "gyro1": ("gyro", 0), "gyro2": ("gyro", 1), "gyro3": ("gyro", 2),
    "uv_x": ("uv_sensor", 0), "uv_y": ("uv_sensor", 1),
    "wheel1": ("wheels", 0), "wheel2": ("wheels", 1), "wheel3": ("wheels", 2),
}
_COMP_INDEX = {c: i for i, c in enumerate(COMPONENTS)}
RECONFIGURATIONS: tuple[str, ...] = ("exclude_sensor", "switch_unit", "safe_mode", "command")
"""Recovery actions :meth:`Simulator.reconfigure` takes (``recovery/table.ActionKind``)."""
_HISTORY_S = 120.0     # s of control-cycle readings kept for a gyro's momentum estimate
_CHANNEL_COMP = {chan: comp for comp, chan in _CHANNELS.items()}
_BLOCK = 2048


class Sample(NamedTuple):
    """One sample: stamp (s), stream name, values (see ``sim.names.STREAMS`` / TRUTH_STREAMS)."""

    stamp_s: float
    stream: str
    values: tuple[float, ...]
    stamp_ns: int
    """The same stamp in integer nanoseconds (exact; use it for message stamps)."""


@dataclass(frozen=True)
class StreamData:
    """All samples of one stream: ``stamps_ns`` (n,), ``values`` (n, k)."""

    stamps_ns: np.ndarray
    values: np.ndarray

    @property
    def stamps_s(self) -> np.ndarray:
        """Stamps in seconds."""
        return self.stamps_ns * 1e-9

    def __len__(self) -> int:
        return int(self.stamps_ns.shape[0])


@dataclass(frozen=True)
class SimResult:
    """Outcome of :func:`simulate`: published streams, ground truth, what produced them.

    Attributes:
        streams: ``gyro``, ``uv_sensor``, ``wheels``, ``torque_cmd`` (exactly what sim_node
            publishes).
        truth: Ground-truth streams (:data:`TRUTH_STREAMS`).
        scenario: The scenario run.
        seed: The seed used.
        duration: Simulated time, s.
    """

    streams: dict[str, StreamData]
    truth: dict[str, StreamData]
    scenario: Scenario
    seed: int
    duration: float
    config: SimConfig = field(repr=False)

    def samples(self) -> Iterator[Sample]:
        """All published and truth samples in time order (the order events() yields)."""
        order = {s: i for i, s in enumerate((*SENSOR_STREAMS, *TRUTH_STREAMS))}
        rows = []
        for name, data in (*self.streams.items(), *self.truth.items()):
            for ns, vals in zip(data.stamps_ns.tolist(), data.values.tolist(), strict=True):
                rows.append((ns, order[name], name, tuple(vals)))
        rows.sort(key=lambda r: (r[0], r[1]))
        for ns, _o, name, vals in rows:
            yield Sample(ns * 1e-9, name, vals, ns)


class _Normals:
    """Standard normal draws of fixed width from one Generator, produced in blocks."""

    def __init__(self, gen: np.random.Generator, width: int) -> None:
        self._gen, self._width, self._rows, self._i = gen, width, [], 0

    def next(self) -> list[float]:
        if self._i >= len(self._rows):
            self._rows = self._gen.standard_normal((_BLOCK, self._width)).tolist()
            self._i = 0
        row = self._rows[self._i]
        self._i += 1
        return row


def _quantize(value: float, lsb: float) -> float:
    return value if lsb <= 0.0 else round(value / lsb) * lsb


class Simulator:
    """Incremental closed-loop simulation; :meth:`events` yields samples in time order.

    Args:
        config: Simulator configuration (:func:`~spacecraft_fdi.sim.load_sim_config`).
        scenario: Scenario (:func:`~spacecraft_fdi.sim.load_scenario`).
        seed: Overrides ``scenario.seed``.
        duration: Overrides ``scenario.duration`` (s).
        truth: Also yield the ground-truth streams.

    Example:
        >>> from spacecraft_fdi.sim import load_sim_config, load_scenario
        >>> sim = Simulator(load_sim_config(), load_scenario("nominal"), duration=0.2)
        >>> [s.stream for s in sim.events()][:4]
        ['gyro', 'uv_sensor', 'wheels', 'torque_cmd']
    """

    def __init__(self, config: SimConfig, scenario: Scenario, *, seed: int | None = None,
                 duration: float | None = None, truth: bool = True) -> None:
        self.config = config
        self.scenario = scenario
        self.seed = int(scenario.seed if seed is None else seed)
        self.duration = float(scenario.duration if duration is None else duration)
        if not self.duration > 0:
            raise ScenarioError(f"{scenario.path or scenario.name}: field 'duration' must be "
                                f"> 0 s, got {self.duration:g}")
        self.truth = truth
        self._pending: deque[tuple[str, str, float | None]] = deque()
        self.reconfigurations: list[tuple[float, str, str]] = []
        """Applied recovery actions: ``(simulated time s, kind, target)``, in order."""

    def reconfigure(self, kind: str, target: str = "", *, since_s: float | None = None) -> None:
        """Queue a recovery action for the flight software's next control cycle (module
        docstring). Safe to call from another thread while :meth:`events` runs.

        Raises:
            ScenarioError: an unknown kind, or a target that is not a component.
        """
        if kind not in RECONFIGURATIONS:
            raise ScenarioError(f"reconfigure: unknown action {kind!r} (known: "
                                f"{', '.join(RECONFIGURATIONS)})")
        if target and target not in _CHANNELS:
            raise ScenarioError(f"reconfigure: unknown target {target!r} (components: "
                                f"{', '.join(_CHANNELS)})")
        self._pending.append((kind, target, since_s))

    def stream_rates(self) -> dict[str, float]:
        """Sample rate of every stream :meth:`events` yields (the truth streams with
        ``truth``), Hz."""
        rates = self.config.rates
        streams = [*SENSOR_STREAMS, *(TRUTH_STREAMS if self.truth else ())]
        return {s: rates["control"] if s == "torque_cmd" else rates["truth_faults"]
                if s == "truth_faults" else rates["truth"] if s.startswith("truth_")
                else rates[s] for s in streams}

    def message_counts(self) -> dict[str, int]:
        """How many samples :meth:`events` will yield per stream (before running it): stamps
        ``k * period`` below the duration. ``simulate --max-messages`` checks their sum."""
        end_ns = round(self.duration * 1e9)
        return {s: -(-end_ns // round(1e9 / r)) for s, r in self.stream_rates().items()}

    # -- plant -------------------------------------------------------------------------------
    def _propagate(self, x: list[float], tau: tuple[float, float, float], dt: float) -> list[float]:
        p = self._p
        ix, iy, iz, w0 = p["Ix"], p["Iy"], p["Iz"], p["w0"]
        dx, dy, dz = self.config.disturbance_torque
        t1, t2, t3 = tau
        coupled = self.config.wheel_gyroscopic_coupling

        def f(s: tuple[float, ...]) -> tuple[float, ...]:
            wx, wy, wz, phi, _th, psi, hx, hy, hz = s
            mx = -(iz - iy) * wy * wz - t1 + dx
            my = -(ix - iz) * wz * wx - t2 + dy
            mz = -(iy - ix) * wx * wy - t3 + dz
            if coupled:
                mx -= wy * hz - wz * hy
                my -= wz * hx - wx * hz
                mz -= wx * hy - wy * hx
            return (mx / ix, my / iy, mz / iz, wx + w0 * psi, wy + w0, wz - w0 * phi)

        n = max(1, math.ceil(dt / self.config.integration_step - 1e-9))
        h = dt / n
        h2, h6 = 0.5 * h, h / 6.0
        wx, wy, wz, phi, th, psi, hx, hy, hz = x
        if not coupled:
            return _rk4_uncoupled(x, n, h, h2, h6, ix, iy, iz, w0, dx, dy, dz, t1, t2, t3)
        for _ in range(n):
            a1 = f((wx, wy, wz, phi, th, psi, hx, hy, hz))
            a2 = f((wx + h2 * a1[0], wy + h2 * a1[1], wz + h2 * a1[2], phi + h2 * a1[3],
                    th + h2 * a1[4], psi + h2 * a1[5], hx + h2 * t1, hy + h2 * t2, hz + h2 * t3))
            a3 = f((wx + h2 * a2[0], wy + h2 * a2[1], wz + h2 * a2[2], phi + h2 * a2[3],
                    th + h2 * a2[4], psi + h2 * a2[5], hx + h2 * t1, hy + h2 * t2, hz + h2 * t3))
            a4 = f((wx + h * a3[0], wy + h * a3[1], wz + h * a3[2], phi + h * a3[3],
                    th + h * a3[4], psi + h * a3[5], hx + h * t1, hy + h * t2, hz + h * t3))
            wx += h6 * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0])
            wy += h6 * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1])
            wz += h6 * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2])
            phi += h6 * (a1[3] + 2.0 * (a2[3] + a3[3]) + a4[3])
            th += h6 * (a1[4] + 2.0 * (a2[4] + a3[4]) + a4[4])
            psi += h6 * (a1[5] + 2.0 * (a2[5] + a3[5]) + a4[5])
            hx += h * t1   # wheel momentum is linear in time over the step (constant torque)
            hy += h * t2
            hz += h * t3
        return [wx, wy, wz, phi, th, psi, hx, hy, hz]

    # -- main loop ---------------------------------------------------------------------------
    def events(self) -> Iterator[Sample]:
        """Yield every published (and, with ``truth``, ground-truth) sample in time order.

        At one instant the order is gyro, uv_sensor, wheels, torque_cmd, then truth streams;
        samples of streams with different rates interleave by stamp.
        """
        cfg, p = self.config, dict(self.config.params)
        self._p = p
        w0 = p["w0"]
        jw = (p["J1"], p["J2"], p["J3"])
        kp = (p["KPx"], p["KPy"], p["KPz"])
        ki = (p["KIx"], p["KIy"], p["KIz"])
        kd = (p["KDx"], p["KDy"], p["KDz"])
        k_phi, k_theta, k_psi = p["K_phi"], p["K_theta"], p["K_psi"]
        limit = cfg.wheel_torque_limit

        ss = np.random.SeedSequence(self.seed)
        kids = ss.spawn(3 + len(self.scenario.faults))
        noise = {"gyro": _Normals(np.random.default_rng(kids[0]), 3),
                 "uv_sensor": _Normals(np.random.default_rng(kids[1]), 2),
                 "wheels": _Normals(np.random.default_rng(kids[2]), 3)}
        fault_noise = [np.random.default_rng(k) for k in kids[3:]]
        sens = {"gyro": cfg.gyro, "uv_sensor": cfg.uv_sensor, "wheels": cfg.wheels}

        # faults per (stream, axis); friction per wheel
        by_channel: dict[tuple[str, int], list[tuple[int, Fault]]] = {}
        friction: list[list[Fault]] = [[], [], []]
        for i, fault in enumerate(self.scenario.faults):
            if fault.type == "friction":
                friction[_CHANNELS[fault.target][1]].append(fault)
            else:
                by_channel.setdefault(_CHANNELS[fault.target], []).append((i, fault))
        held: dict[int, float] = {}           # stuck fault index -> held value
        last_out: dict[tuple[str, int], float] = {}

        x = [*cfg.initial_rate, *cfg.initial_attitude,
             *(j * v for j, v in zip(jw, cfg.initial_wheel_speed, strict=True))]
        hat = list(cfg.initial_estimate)
        g_trim = [w + b for w, b in zip(cfg.initial_rate, cfg.gyro.bias, strict=True)]
        if cfg.initial_integrator is None:
            eta = [(-(kp[i] * hat[i] + kd[i] * g_trim[i]) / ki[i]) if ki[i] != 0.0 else 0.0
                   for i in range(3)]
        else:
            eta = list(cfg.initial_integrator)
        latest = {"gyro": list(g_trim), "uv_sensor": list(cfg.initial_attitude[:2]),
                  "wheels": list(cfg.initial_wheel_speed)}
        inertia = (p["Ix"], p["Iy"], p["Iz"])
        # recovery (module docstring): gyro axis -> total momentum H_i; UV channels excluded;
        # wheels switched to their backup; control-cycle readings for the momentum estimate
        momentum: dict[int, float] = {}
        uv_off: set[int] = set()
        switched: set[int] = set()
        readings: deque[tuple[float, tuple[float, ...], tuple[float, ...]]] = deque(
            maxlen=max(1, round(_HISTORY_S * cfg.rates["control"])))
        u = [0.0, 0.0, 0.0]
        tau = (0.0, 0.0, 0.0)
        first_control = True
        dev = [0.0] * len(COMPONENTS)

        rates = cfg.rates
        rate_of = self.stream_rates()
        streams = list(rate_of)
        period = {s: round(1e9 / rate_of[s]) for s in streams}
        count = {s: 0 for s in streams}
        next_ns = {s: 0 for s in streams}
        faulty = {stream for stream, _axis in by_channel}
        end_ns = round(self.duration * 1e9)
        start_ns = round(cfg.start_time * 1e9)
        t_cur = 0
        dt_c = 1.0 / rates["control"]

        def wheel_torques(t: float) -> tuple[float, float, float]:
            out = []
            for i in range(3):
                torque = -u[i]
                extra = 0.0
                for fault in friction[i] if i not in switched else ():
                    if fault.active(t):
                        extra += fault.magnitude  # type: ignore[operator]
                dev_index = _COMP_INDEX[f"wheel{i + 1}"]
                dev[dev_index] = extra
                out.append(min(limit, max(-limit, torque + extra)))
            return (out[0], out[1], out[2])

        while True:
            t_ns = min(next_ns.values())
            if t_ns >= end_ns:
                return
            if t_ns > t_cur:
                x = self._propagate(x, tau, (t_ns - t_cur) * 1e-9)
                t_cur = t_ns
            t = t_ns * 1e-9
            stamp_ns = start_ns + t_ns
            stamp = stamp_ns * 1e-9
            for stream in streams:
                if next_ns[stream] != t_ns:
                    continue
                count[stream] += 1
                next_ns[stream] = count[stream] * period[stream]
                if stream in sens:
                    model = sens[stream]
                    z = noise[stream].next()
                    if stream == "gyro":
                        true = x[0:3]
                    elif stream == "uv_sensor":
                        true = x[3:5]
                    else:
                        true = [x[6] / jw[0], x[7] / jw[1], x[8] / jw[2]]
                    if stream not in faulty:      # fast path: no fault ever on this stream
                        sig, lsb = model.sigma, model.quantization
                        if lsb <= 0.0:    # _quantize is the identity: skip its call
                            clean = tuple([tv + bv + sig * zv for tv, zv, bv
                                           in zip(true, z, model.bias, strict=False)])
                        else:
                            clean = tuple([_quantize(tv + bv + sig * zv, lsb) for tv, zv, bv
                                           in zip(true, z, model.bias, strict=False)])
                        if stream in latest:
                            latest[stream] = list(clean)
                        yield Sample(stamp, stream, clean, stamp_ns)
                        continue
                    out: list[float | None] = []
                    for axis, (tv, zv, bv) in enumerate(zip(true, z, model.bias, strict=False)):
                        nominal = _quantize(tv + bv + model.sigma * zv, model.quantization)
                        value: float | None = nominal
                        for fi, fault in by_channel.get((stream, axis), ()):
                            if not fault.active(t):
                                held.pop(fi, None)
                                continue
                            value = _apply(fault, fi, value, t, held,
                                           last_out.get((stream, axis), nominal), fault_noise)
                            if value is None:
                                break
                        comp = _CHANNEL_COMP[(stream, axis)]
                        if value is not None:
                            last_out[(stream, axis)] = value
                            dev[_COMP_INDEX[comp]] = value - nominal
                        else:
                            dev[_COMP_INDEX[comp]] = 0.0
                        out.append(value)
                    if stream in latest:
                        lv = latest[stream]
                        for axis, value in enumerate(out):
                            if value is not None:
                                lv[axis] = value
                    if all(v is None for v in out):
                        continue
                    if any(v is None for v in out):
                        # a dropout of one axis: the message still carries the other axes and
                        # NaN for the dropped one (documented in docs/simulator.md)
                        out = [math.nan if v is None else v for v in out]
                    yield Sample(stamp, stream, tuple(out), stamp_ns)  # type: ignore[arg-type]
                elif stream == "torque_cmd":
                    g, uv = latest["gyro"], latest["uv_sensor"]
                    wheel = latest["wheels"]
                    readings.append((t, tuple(g), tuple(wheel)))
                    while self._pending:
                        self._apply(self._pending.popleft(), t, readings, inertia, jw,
                                    momentum, uv_off, switched)
                    if momentum:
                        g = list(g)
                        for i, h_i in momentum.items():
                            g[i] = (h_i - jw[i] * wheel[i]) / inertia[i]
                    kx = 0.0 if 0 in uv_off else 1.0
                    ky = 0.0 if 1 in uv_off else 1.0
                    if not first_control:
                        ph, th, ps = hat
                        hat = [ph + dt_c * (w0 * ps + g[0] + kx * k_phi * (uv[0] - ph)),
                               th + dt_c * (w0 + g[1] + ky * k_theta * (uv[1] - th)),
                               ps + dt_c * (-w0 * ph + g[2] + kx * k_psi * (uv[0] - ph))]
                    first_control = False
                    new_u = []
                    for i in range(3):
                        e_try = eta[i] + (dt_c * hat[i] if t_ns > 0 else 0.0)
                        raw = kp[i] * hat[i] + ki[i] * e_try + kd[i] * g[i]
                        if abs(raw) > limit:
                            raw = kp[i] * hat[i] + ki[i] * eta[i] + kd[i] * g[i]
                        else:
                            eta[i] = e_try
                        new_u.append(min(limit, max(-limit, raw)))
                    u = new_u
                    tau = wheel_torques(t)
                    yield Sample(stamp, stream, (u[0], u[1], u[2]), stamp_ns)
                elif stream == "truth_angular_velocity":
                    yield Sample(stamp, stream, (x[0], x[1], x[2]), stamp_ns)
                elif stream == "truth_attitude":
                    yield Sample(stamp, stream, (x[3], x[4], x[5]), stamp_ns)
                elif stream == "truth_wheels":
                    yield Sample(stamp, stream, (x[6] / jw[0], x[7] / jw[1], x[8] / jw[2],
                                                 *tau), stamp_ns)
                else:  # truth_faults
                    active = [0.0] * len(COMPONENTS)
                    for fault in self.scenario.faults:
                        if fault.active(t):
                            active[_COMP_INDEX[fault.target]] = 1.0
                    yield Sample(stamp, stream, (*active, *dev), stamp_ns)


    def _apply(self, action: tuple[str, str, float | None], t: float,
               readings: deque[tuple[float, tuple[float, ...], tuple[float, ...]]],
               inertia: tuple[float, float, float], jw: tuple[float, float, float],
               momentum: dict[int, float], uv_off: set[int], switched: set[int]) -> None:
        """Apply one queued recovery action at control time ``t`` (s)."""
        kind, target, since = action
        self.reconfigurations.append((t, kind, target))
        if not target:
            return
        stream, axis = _CHANNELS[target]
        if kind == "exclude_sensor" and stream == "gyro" and axis not in momentum:
            before = (since if since is not None else t) - 0.5
            pick = readings[-1]
            for r in readings:
                if r[0] <= before:
                    pick = r
            momentum[axis] = inertia[axis] * pick[1][axis] + jw[axis] * pick[2][axis]
        elif kind == "exclude_sensor" and stream == "uv_sensor":
            uv_off.add(axis)
        elif kind == "switch_unit" and stream == "wheels":
            switched.add(axis)


def _rk4_uncoupled(x: list[float], n: int, h: float, h2: float, h6: float, ix: float,
                   iy: float, iz: float, w0: float, dx: float, dy: float, dz: float,
                   t1: float, t2: float, t3: float) -> list[float]:
    """:meth:`Simulator._propagate` without the wheel gyroscopic coupling, the stage function
    written out: the same floating-point operations in the same order (bit-identical states,
    ``test/campaign/test_campaign_throughput.py``), without a call and a tuple per stage.
    Without the coupling the derivatives read neither theta nor the wheel momenta, so the
    stages skip them (the momenta grow linearly over the step, as there)."""
    wx, wy, wz, phi, th, psi, hx, hy, hz = x
    cx, cy, cz = -(iz - iy), -(ix - iz), -(iy - ix)
    for _ in range(n):
        a10 = (cx * wy * wz - t1 + dx) / ix
        a11 = (cy * wz * wx - t2 + dy) / iy
        a12 = (cz * wx * wy - t3 + dz) / iz
        a13, a14, a15 = wx + w0 * psi, wy + w0, wz - w0 * phi
        bx, by, bz = wx + h2 * a10, wy + h2 * a11, wz + h2 * a12
        bphi, bpsi = phi + h2 * a13, psi + h2 * a15
        a20 = (cx * by * bz - t1 + dx) / ix
        a21 = (cy * bz * bx - t2 + dy) / iy
        a22 = (cz * bx * by - t3 + dz) / iz
        a23, a24, a25 = bx + w0 * bpsi, by + w0, bz - w0 * bphi
        bx, by, bz = wx + h2 * a20, wy + h2 * a21, wz + h2 * a22
        bphi, bpsi = phi + h2 * a23, psi + h2 * a25
        a30 = (cx * by * bz - t1 + dx) / ix
        a31 = (cy * bz * bx - t2 + dy) / iy
        a32 = (cz * bx * by - t3 + dz) / iz
        a33, a34, a35 = bx + w0 * bpsi, by + w0, bz - w0 * bphi
        bx, by, bz = wx + h * a30, wy + h * a31, wz + h * a32
        bphi, bpsi = phi + h * a33, psi + h * a35
        a40 = (cx * by * bz - t1 + dx) / ix
        a41 = (cy * bz * bx - t2 + dy) / iy
        a42 = (cz * bx * by - t3 + dz) / iz
        a43, a44, a45 = bx + w0 * bpsi, by + w0, bz - w0 * bphi
        wx += h6 * (a10 + 2.0 * (a20 + a30) + a40)
        wy += h6 * (a11 + 2.0 * (a21 + a31) + a41)
        wz += h6 * (a12 + 2.0 * (a22 + a32) + a42)
        phi += h6 * (a13 + 2.0 * (a23 + a33) + a43)
        th += h6 * (a14 + 2.0 * (a24 + a34) + a44)
        psi += h6 * (a15 + 2.0 * (a25 + a35) + a45)
        hx += h * t1
        hy += h * t2
        hz += h * t3
    return [wx, wy, wz, phi, th, psi, hx, hy, hz]


def _apply(fault: Fault, index: int, value: float | None, t: float, held: dict[int, float],
           last: float, fault_noise: list[np.random.Generator]) -> float | None:
    """Apply one active fault to a sensor value (``None`` = no sample)."""
    if value is None:
        return None
    kind, m = fault.type, fault.magnitude
    if kind == "bias":
        return value + m  # type: ignore[operator]
    if kind == "drift":
        return value + m * (t - fault.start)  # type: ignore[operator]
    if kind == "scale":
        return value * m  # type: ignore[operator]
    if kind == "saturation":
        return float(m)  # type: ignore[arg-type]
    if kind == "stuck":
        if index not in held:
            held[index] = float(m) if m is not None else last
        return held[index]
    if kind == "noise":
        return value + float(m) * float(fault_noise[index].standard_normal())  # type: ignore[arg-type]
    if kind == "dropout":
        return None
    raise ValueError(f"fault type {kind!r} does not apply to a sensor")  # pragma: no cover


def simulate(config: SimConfig, scenario: Scenario, *, seed: int | None = None,
             duration: float | None = None, truth: bool = True) -> SimResult:
    """Run a whole scenario and return per-stream arrays (same samples as :class:`Simulator`).

    Example:
        >>> from spacecraft_fdi.sim import load_sim_config, load_scenario
        >>> r = simulate(load_sim_config(), load_scenario("nominal"), duration=1.0)
        >>> len(r.streams["gyro"]), r.streams["torque_cmd"].values.shape
        (10, (10, 3))
    """
    sim = Simulator(config, scenario, seed=seed, duration=duration, truth=truth)
    km = native.kernel("sim", what="simulator") if _native_applies(sim) else None
    if km is not None:
        return _simulate_native(sim, km)
    widths = {**{s: len(STREAMS[s]) for s in SENSOR_STREAMS},
              **{s: len(v) for s, v in TRUTH_STREAMS.items()}}
    stamps: dict[str, list[int]] = {s: [] for s in widths}
    values: dict[str, list[tuple[float, ...]]] = {s: [] for s in widths}
    for sample in sim.events():
        stamps[sample.stream].append(sample.stamp_ns)
        values[sample.stream].append(sample.values)

    def pack(name: str) -> StreamData:
        return StreamData(np.asarray(stamps[name], dtype=np.int64),
                          np.asarray(values[name], dtype=float).reshape(-1, widths[name]))

    return SimResult(
        streams={s: pack(s) for s in SENSOR_STREAMS},
        truth={s: pack(s) for s in TRUTH_STREAMS} if truth else {},
        scenario=scenario, seed=sim.seed, duration=sim.duration, config=config,
    )


def native_available() -> bool:
    """Whether the C closed loop (``_simc``, :func:`simulate`'s fast path) is built."""
    return native.built("sim") is not None


def _native_applies(sim: Simulator) -> bool:
    """The runs the C closed loop reproduces: no fault, no truth streams, no wheel gyroscopic
    coupling, no quantisation (the campaign's nominal runs)."""
    cfg = sim.config
    return (not sim.truth and not sim.scenario.faults and not cfg.wheel_gyroscopic_coupling
            and all(m.quantization <= 0.0 and len(m.bias) >= w
                    for m, w in ((cfg.gyro, 3), (cfg.uv_sensor, 2), (cfg.wheels, 3))))


def _simulate_native(sim: Simulator, km: Any) -> SimResult:
    """:func:`simulate` of a run :func:`_native_applies` to, by ``_simc.closed_loop``: the
    loop of :meth:`Simulator.events` in C, the same operations in the same order (the same
    bits, ``test/campaign/test_campaign_throughput.py``); the noise draws are Python's, in the
    blocks :class:`_Normals` draws them."""
    cfg, p = sim.config, dict(sim.config.params)
    counts = sim.message_counts()
    jw = (p["J1"], p["J2"], p["J3"])
    kp = (p["KPx"], p["KPy"], p["KPz"])
    ki = (p["KIx"], p["KIy"], p["KIz"])
    kd = (p["KDx"], p["KDy"], p["KDz"])
    x0 = [*cfg.initial_rate, *cfg.initial_attitude,
          *(j * v for j, v in zip(jw, cfg.initial_wheel_speed, strict=True))]
    hat = list(cfg.initial_estimate)
    g_trim = [w + b for w, b in zip(cfg.initial_rate, cfg.gyro.bias, strict=True)]
    if cfg.initial_integrator is None:
        eta = [(-(kp[i] * hat[i] + kd[i] * g_trim[i]) / ki[i]) if ki[i] != 0.0 else 0.0
               for i in range(3)]
    else:
        eta = list(cfg.initial_integrator)
    kids = np.random.SeedSequence(sim.seed).spawn(3 + len(sim.scenario.faults))
    noise = []
    for kid, stream, width in ((kids[0], "gyro", 3), (kids[1], "uv_sensor", 2),
                               (kids[2], "wheels", 3)):
        gen = np.random.default_rng(kid)
        blocks = -(-counts[stream] // _BLOCK)
        rows = [gen.standard_normal((_BLOCK, width)) for _ in range(blocks)]
        noise.append(np.ascontiguousarray(
            np.concatenate(rows)[:counts[stream]] if rows else np.zeros((0, width))))
    params = (p["Ix"], p["Iy"], p["Iz"], p["w0"], *jw, *kp, *ki, *kd, p["K_phi"],
              p["K_theta"], p["K_psi"], cfg.wheel_torque_limit, *cfg.disturbance_torque,
              cfg.integration_step, 1.0 / cfg.rates["control"], cfg.gyro.sigma,
              cfg.uv_sensor.sigma, cfg.wheels.sigma, *cfg.gyro.bias[:3], *cfg.uv_sensor.bias[:2],
              *cfg.wheels.bias[:3], *x0, *hat, *eta)
    rates = sim.stream_rates()
    periods = tuple(round(1e9 / rates[s]) for s in SENSOR_STREAMS)
    widths = {s: len(STREAMS[s]) for s in SENSOR_STREAMS}
    out = {s: (np.zeros(counts[s], dtype=np.int64), np.zeros((counts[s], widths[s])))
           for s in SENSOR_STREAMS}
    km.closed_loop(tuple(float(v) for v in params), periods, round(sim.duration * 1e9),
                      round(cfg.start_time * 1e9), *noise,
                      *(a for s in SENSOR_STREAMS for a in out[s]))
    return SimResult(streams={s: StreamData(*out[s]) for s in SENSOR_STREAMS}, truth={},
                     scenario=sim.scenario, seed=sim.seed, duration=sim.duration, config=cfg)
