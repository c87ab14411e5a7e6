# SPDX-License-Identifier: Apache-2.0
"""The extension points (docs/ARCHITECTURE.md, "Extension points"): a toy residual test, a
toy channel check, a toy filter kind and a toy fast codec, each added from this file alone
(registered by name, named in a thresholds file and an interface file written here), run
through a real pipeline and a replay of a short recording, live path and batch path; and the
one-line errors for names nobody registered."""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from spacecraft_fdi.bag import BagWriter
from spacecraft_fdi.bag.codecs import CODECS, register_codec
from spacecraft_fdi.bag.convert import StreamCodec
from spacecraft_fdi.bag.samples import replay_bag
from spacecraft_fdi.contract import FdiConfig, Stream
from spacecraft_fdi.detection.extensions import (
    CHANNEL_CHECKS,
    RESIDUAL_TESTS,
    ResidualTestContext,
    register_channel_check,
    register_residual_test,
)
from spacecraft_fdi.errors import ConfigError, OptionError, UnknownNameError
from spacecraft_fdi.fdi.pipeline import build_pipeline
from spacecraft_fdi.interface import load_interface
from spacecraft_fdi.residuals.compile import svf_matrices
from spacecraft_fdi.residuals.filters import FILTERS, register_filter_kind
from spacecraft_fdi.resources import config_path

WRENCH = "geometry_msgs/msg/WrenchStamped"


# -- the four toys: nothing below touches the package's sources --------------------------------

class ToyLevel:
    """Residual test: alarms on one tick above ``factor`` x the threshold (no persistence)."""

    labels = ("toy_level",)

    def __init__(self, thresholds: Sequence[float], factor: float) -> None:
        self.limits = [t * factor for t in thresholds]
        self.out = [0] * len(self.limits)
        self.ticks = 0

    def step(self, tick: int, values: Sequence[float], valid: Sequence[bool]) -> list[int]:
        self.ticks += 1
        out = self.out
        for i, (v, ok, lim) in enumerate(zip(values, valid, self.limits, strict=True)):
            out[i] = 1 if ok and abs(v) > lim else 0
        return out


def toy_level(ctx: ResidualTestContext, options: Mapping[str, Any]) -> ToyLevel:
    if set(options) - {"factor"}:
        raise ConfigError(f"{ctx.source}: toy_level takes 'factor' only")
    return ToyLevel(ctx.thresholds, float(options.get("factor", 1.0)))


class ToyJump:
    """Channel check: a sample-to-sample jump above ``k`` noise sigmas, held ``hold``
    samples."""

    verdict = "JUMP"

    def __init__(self, limit: float, hold: int) -> None:
        self.limit, self.hold = limit, hold
        self.reset()

    def reset(self) -> None:
        self.last: float | None = None
        self.left = 0

    def update(self, value: float) -> bool:
        if self.last is not None and abs(value - self.last) > self.limit:
            self.left = self.hold
        elif self.left:
            self.left -= 1
        self.last = value
        return self.left > 0


def toy_jump(settings: Any, options: Mapping[str, Any]) -> ToyJump:
    sigma = settings.noise_sigma or 1e-6
    return ToyJump(float(options.get("k", 20.0)) * sigma * math.sqrt(2.0),
                   int(options.get("hold", 30)))


class ToyEuler:
    """Filter kind: the binomial SVF discretised by forward Euler (``I + A dt``, ``B dt``)
    instead of the exact zero-order hold."""

    def __init__(self) -> None:
        self.calls = 0

    def matrices(self, order: int, cutoff_hz: float, dt: float
                 ) -> tuple[np.ndarray, np.ndarray]:
        self.calls += 1
        wc = 2.0 * math.pi * cutoff_hz
        coeffs = np.poly(np.full(order, -wc))
        a = np.zeros((order, order))
        a[:-1, 1:] = np.eye(order - 1)
        a[-1, :] = -coeffs[1:][::-1]
        b = np.zeros(order)
        b[-1] = wc ** order
        return np.eye(order) + a * dt, b * dt


class ToyWrenchCodec:
    """Fast codec of WrenchStamped torques (``wrench.torque.x/y/z``), hand-written CDR."""

    def __init__(self) -> None:
        self.decoded = 0
        self.encoded = 0

    @staticmethod
    def _axes(stream: Stream) -> tuple[int, ...] | None:
        axes = {"wrench.torque.x": 3, "wrench.torque.y": 4, "wrench.torque.z": 5}
        paths = [c.path.text for c in stream.channels]
        return tuple(axes[p] for p in paths) if all(p in axes for p in paths) else None

    def decoder(self, stream: Stream, schema: str | bytes | None):
        pick = self._axes(stream)
        if pick is None:
            return None

        def decode(data: bytes):
            if len(data) < 16 or data[:4] != b"\x00\x01\x00\x00":
                return None
            sec, nsec, n = struct.unpack_from("<iII", data, 4)
            start = 16 + n
            start += (-(start - 4)) % 8
            if len(data) != start + 48:
                return None
            v = struct.unpack_from("<6d", data, start)
            self.decoded += 1
            return sec * 1_000_000_000 + nsec, tuple(v[i] for i in pick)
        return decode

    def encoder(self, stream: Stream):
        pick = self._axes(stream)
        if pick is None or stream.constants:
            return None
        frame = stream.frame_id.encode() + b"\x00"

        def encode(ns: int, values: Sequence[float]) -> bytes:
            self.encoded += 1
            sec, nsec = divmod(ns, 1_000_000_000)
            body = struct.pack("<iII", sec, nsec, len(frame)) + frame
            body += b"\x00" * ((-len(body)) % 8)
            v = [0.0] * 6
            for i, x in zip(pick, values, strict=True):
                v[i] = float(x)
            return b"\x00\x01\x00\x00" + body + struct.pack("<6d", *v)
        return encode


@pytest.fixture(scope="module")
def toys():
    """Register the toys (and take them out again afterwards)."""
    made = {"filter": ToyEuler(), "codec": ToyWrenchCodec()}
    register_residual_test("toy_level", toy_level)
    register_channel_check("toy_jump", toy_jump)
    register_filter_kind("toy_euler", made["filter"])
    register_codec(WRENCH, made["codec"])
    yield made
    RESIDUAL_TESTS.unregister("toy_level")
    CHANNEL_CHECKS.unregister("toy_jump")
    FILTERS.unregister("toy_euler")
    CODECS.unregister(WRENCH)


# -- the files naming them -------------------------------------------------------------------

def _interface(tmp: Path, checks: Any = None) -> Path:
    """The probe's interface with torque commands as WrenchStamped and a check on g1."""
    raw = yaml.safe_load(config_path("interfaces", "deep_space_probe.yaml").read_text())
    torque = raw["streams"]["torque_cmd"]
    torque["type"] = WRENCH
    for f in torque["fields"].values():
        f["path"] = f["path"].replace("vector.", "wrench.torque.")
    g1 = raw["streams"]["gyro"]["fields"]["g1"]
    g1.setdefault("monitor", {})["checks"] = checks if checks is not None else \
        [{"name": "toy_jump", "k": 20.0, "hold": 30}]
    path = tmp / "interfaces" / "deep_space_probe.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def _thresholds(tmp: Path, *, tests: Any = None, kind: str | None = None) -> Path:
    raw = yaml.safe_load(config_path("thresholds.yaml").read_text())
    if tests is not None:
        raw["tests"] = tests
    if kind is not None:
        raw["filter"]["kind"] = kind
    path = tmp / f"thresholds-{kind or 'svf'}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


TESTS = ["threshold", "cusum", "window", {"name": "toy_level", "factor": 0.8}]


def _config(tmp: Path, **kw: Any) -> FdiConfig:
    return FdiConfig.default(interface=_interface(tmp), **kw)


@pytest.fixture(scope="module")
def recording(tmp_path_factory, toys):
    """A 200 s probe recording, gyro 1 biased by 0.01 rad/s from 120 s, written through the
    interface's codecs (the torque commands by the toy codec)."""
    from spacecraft_fdi.sim import load_sim_config
    from spacecraft_fdi.sim.scenario import scenario_from_dict
    from spacecraft_fdi.sim.simulator import simulate

    tmp = tmp_path_factory.mktemp("ext")
    iface = load_interface(_interface(tmp))
    sc = scenario_from_dict({"duration": 200.0, "seed": 4, "faults": [
        {"target": "gyro1", "type": "bias", "start": 120.0, "magnitude": 0.01}]})
    res = simulate(load_sim_config(), sc, truth=False)
    bag = tmp / "toy.mcap"
    events = []
    with BagWriter(bag) as writer:
        for stream in iface.streams:
            writer.add_topic(stream.topic, stream.msgtype)
            enc = StreamCodec(stream).cdr_encoder()
            assert enc is not None, stream.msgtype
            d = res.streams[stream.name]
            for ns, row in zip(d.stamps_ns.tolist(), np.asarray(d.values).tolist(), strict=True):
                events.append((ns, stream.topic, stream.msgtype, enc(ns, row)))
        for ns, topic, msgtype, data in sorted(events, key=lambda e: e[0]):
            writer.write_serialized(topic, msgtype, data, ns)
    assert toys["codec"].encoded == len(res.streams["torque_cmd"].stamps_ns)
    return tmp, bag


def test_registered_toys_run_through_a_real_replay(recording, toys):
    tmp, bag = recording
    cfg = _config(tmp, thresholds=_thresholds(tmp, tests=TESTS))
    pipe = build_pipeline(cfg)
    assert [n for n, _o in pipe.tests] == ["threshold", "cusum", "window", "toy_level"]
    assert [type(t).__name__ for t in pipe.make_detector().tests] == ["SequentialTest",
                                                                     "ToyLevel"]
    decoded = toys["codec"].decoded
    live = replay_bag(bag, config=cfg)
    assert toys["codec"].decoded > decoded               # the toy codec read the torques
    outs = live.outputs
    assert outs and outs[-1].stamp_s > 190.0
    # the toy residual test: its evidence, and FAULT states it set
    toy_hits = [o for o in outs if any("toy_level" in ev for ev in o.evidence.values())]
    assert toy_hits and min(o.stamp_s for o in toy_hits) >= 120.0
    # the toy channel check: its verdict on g1 at the bias step, evidence of the diagnosis
    jumps = [o for o in outs if o.monitors.get("g1") == "JUMP"]
    assert jumps and 120.0 <= jumps[0].stamp_s < 125.0
    assert not [o for o in outs if o.stamp_s < 120.0 and o.monitors]
    # the batch engine runs the same toys to the same outputs
    batch = replay_bag(bag, config=cfg, engine="batch")
    assert [(o.stamp_s, o.states, o.fired, dict(o.evidence), dict(o.monitors))
            for o in batch.outputs] == \
        [(o.stamp_s, o.states, o.fired, dict(o.evidence), dict(o.monitors)) for o in outs]


def test_without_the_toys_named_the_replay_is_the_packaged_one(recording, toys):
    """A file naming the default tests explicitly gives what naming none gives."""
    tmp, bag = recording
    plain = replay_bag(bag, config=_config(tmp))
    named = replay_bag(bag, config=_config(tmp, thresholds=_thresholds(
        tmp, tests=["threshold", "cusum", "window"])))
    assert [(o.states, o.fired, dict(o.evidence)) for o in plain.outputs] == \
        [(o.states, o.fired, dict(o.evidence)) for o in named.outputs]
    assert not any("toy_level" in ev for o in plain.outputs for ev in o.evidence.values())
    # leaving the sequential tests out: only the threshold test's evidence remains
    thr_only = replay_bag(bag, config=_config(tmp, thresholds=_thresholds(
        tmp, tests=["threshold"])))
    assert {t for o in thr_only.outputs for ev in o.evidence.values() for t in ev} <= \
        {"threshold"}


def test_a_toy_filter_kind_is_what_the_bank_runs(recording, toys):
    tmp, bag = recording
    cfg = _config(tmp, thresholds=_thresholds(tmp, kind="toy_euler"))
    pipe = build_pipeline(cfg)
    assert pipe.bank.spec.kind == "toy_euler"
    ad, bd = toys["filter"].matrices(pipe.bank.order, pipe.bank.spec.cutoff_hz, pipe.bank.dt)
    assert np.array_equal(pipe.bank.ad, ad) and np.array_equal(pipe.bank.bd, bd)
    zoh, _ = svf_matrices(pipe.bank.order, pipe.bank.spec.cutoff_hz, pipe.bank.dt)
    assert not np.allclose(pipe.bank.ad, zoh, rtol=0, atol=1e-6)
    euler = replay_bag(bag, config=cfg).outputs
    svf = replay_bag(bag, config=_config(tmp)).outputs
    assert len(euler) == len(svf)
    re_ = np.array([o.residuals for o in euler])
    rs = np.array([o.residuals for o in svf])
    late = slice(len(rs) // 2, len(rs) * 3 // 5)          # warm, before the fault
    assert np.isfinite(re_[late]).all() and not np.array_equal(re_[late], rs[late])
    # a bank of another kind is another cache entry: the svf bank is not served for it
    assert build_pipeline(_config(tmp)).bank.spec.kind == "svf"


def test_unknown_names_are_one_line_errors_listing_the_registered(tmp_path, toys):
    bad_test = _thresholds(tmp_path, tests=["threshold", "nope"])
    with pytest.raises(UnknownNameError, match=r"thresholds-svf\.yaml: tests\[1\]: no residual "
                       r"test 'nope' \(registered: .*threshold.*cusum.*window.*toy_level"):
        build_pipeline(_config(tmp_path, thresholds=bad_test))
    with pytest.raises(UnknownNameError, match=r"filter\.kind: no filter kind 'nope' "
                       r"\(registered: svf, toy_euler\)"):
        build_pipeline(_config(tmp_path, thresholds=_thresholds(tmp_path, kind="nope")))
    iface = _interface(tmp_path, checks=["frozen", "nope"])
    with pytest.raises(UnknownNameError, match=r"g1: monitor\.checks\[1\]: no channel check "
                       r"'nope' \(registered: range, rail, frozen, noise, toy_jump\)"):
        build_pipeline(FdiConfig.default(interface=iface))
    for err in (UnknownNameError, ValueError, KeyError):
        with pytest.raises(err):
            build_pipeline(_config(tmp_path, thresholds=bad_test))


def test_malformed_selections_and_registrations_are_refused(tmp_path, toys):
    with pytest.raises(ConfigError, match=r"tests\[0\]: must be a name or a mapping"):
        build_pipeline(_config(tmp_path, thresholds=_thresholds(tmp_path, tests=[3])))
    with pytest.raises(ConfigError, match=r"tests: toy_level given twice"):
        build_pipeline(_config(tmp_path, thresholds=_thresholds(
            tmp_path, tests=["toy_level", "toy_level"])))
    cfg = _config(tmp_path, thresholds=_thresholds(tmp_path, tests=[
        {"name": "cusum", "h": 3}]))
    with pytest.raises(ConfigError, match=r"'cusum' takes no options"):
        build_pipeline(cfg).make_detector()
    from spacecraft_fdi.errors import InterfaceError

    with pytest.raises(InterfaceError, match=r"g1\.monitor\.checks\[0\]: must be a name"):
        load_interface(_interface(tmp_path, checks=[{"k": 1}]))
    with pytest.raises(OptionError, match="already registered"):
        register_residual_test("cusum", toy_level)
    with pytest.raises(OptionError, match="built into the monitor"):
        register_channel_check("frozen", toy_jump)
    with pytest.raises(OptionError, match="needs a matrices"):
        register_filter_kind("broken", object())  # type: ignore[arg-type]
    with pytest.raises(OptionError, match="needs decoder"):
        register_codec("std_msgs/msg/Float64", object())  # type: ignore[arg-type]


def test_the_thresholds_file_keeps_the_names_it_was_given(tmp_path):
    from spacecraft_fdi.detection.thresholds import load_thresholds, write_thresholds

    src = load_thresholds(_thresholds(tmp_path, tests=TESTS, kind="toy_euler"))
    assert src.filter_kind == "toy_euler" and src.integrator == "leaky"
    assert src.tests == (("threshold", {}), ("cusum", {}), ("window", {}),
                         ("toy_level", {"factor": 0.8}))
    again = load_thresholds(write_thresholds(tmp_path / "again.yaml", src))
    assert (again.filter_kind, again.integrator, again.tests) == \
        (src.filter_kind, src.integrator, src.tests)
    plain = load_thresholds(write_thresholds(tmp_path / "plain.yaml", load_thresholds()))
    assert (plain.filter_kind, plain.integrator, plain.tests) == ("svf", "leaky", None)
    raw = yaml.safe_load((tmp_path / "plain.yaml").read_text())
    assert "tests" not in raw and set(raw["filter"]) == {"cutoff_hz", "leak_time_s", "order"}
