# SPDX-License-Identifier: Apache-2.0
"""fdi_node as a real process over DDS: parameters, inputs faults, logging and signals."""

from __future__ import annotations

import math
import signal
import time
from pathlib import Path

import pytest
import yaml
from conftest import ROOT, wait_for
from hil_tools import Listener, NodeProcess, fdi_node_args, kill_quietly, wait_matched

from spacecraft_fdi.errors import ConfigError

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # processes over DDS

STREAM_VALUES = {"gyro": (0.0, 0.0, 0.0), "uv_sensor": (0.0, 0.0), "wheels": (0.0, 0.0, 0.0),
                 "torque_cmd": (0.0, 0.0, 0.0)}


# -- parameters ---------------------------------------------------------------------------------
def _declare(overrides: dict):
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from spacecraft_fdi.ros.params import declare_all, node_params

    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("fdi_node", context=ctx, parameter_overrides=[
        Parameter(k, value=v) for k, v in overrides.items()])
    try:
        return declare_all(node, node_params())
    finally:
        node.destroy_node()
        ctx.try_shutdown()


@pytest.mark.parametrize(("overrides", "match"), [
    ({"eval_rate_hz": 5000.0}, r"'eval_rate_hz' = 5000.0 out of range \[0.1, 1000.0\]"),
    ({"eval_rate_hz": 10}, r"'eval_rate_hz': wrong type, expected float, got 10 \(write e.g"),
    ({"persistence_on": 0}, r"'persistence_on' = 0 out of range \[1, 100000\]"),
    ({"persistence_off": "many"}, r"'persistence_off': wrong type, expected int"),
    ({"qos_depth": 0}, r"'qos_depth' = 0 out of range"),
    ({"log_compression": "gzip"}, r"'log_compression' = 'gzip': must be one of zstd, lz4, none"),
    ({"topics.gyro": ""}, r"'topics.gyro': empty topic name"),
])
def test_bad_parameter_refused(overrides, match):
    with pytest.raises(ConfigError, match=match):
        _declare(overrides)


def test_parameters_declared_with_descriptors():
    from spacecraft_fdi.ros.params import PARAMS, descriptor, node_params

    values = _declare({"eval_rate_hz": 20.0})
    assert values["eval_rate_hz"] == 20.0
    assert set(values) == set(node_params()) == {*PARAMS, "topics.gyro", "topics.uv_sensor",
                                                 "topics.wheels", "topics.torque_cmd"}
    d = descriptor("eval_rate_hz", PARAMS["eval_rate_hz"])
    assert d.floating_point_range[0].to_value == 1000.0 and "Hz" in d.description
    # writable while unconfigured (read at configure); autostart only at start
    assert not d.read_only and "read at configure" in d.additional_constraints
    assert descriptor("autostart", PARAMS["autostart"]).read_only
    assert not descriptor("diagnostics_period_s", PARAMS["diagnostics_period_s"]).read_only


def test_params_file_lists_every_parameter_with_its_default():
    """config/fdi.yaml is the generated defaults file (same keys, nesting and values)."""
    from spacecraft_fdi.ros.params import PARAMS, params_file_text

    shipped = yaml.safe_load((ROOT / "config" / "fdi.yaml").read_text())
    assert shipped == yaml.safe_load(params_file_text())
    assert list(shipped) == ["/**"]          # any node name, any namespace
    assert len(shipped["/**"]["ros__parameters"]["topics"]) == 4
    assert "qos_reliability" in PARAMS


def test_make_config_copies_the_parameters_and_refuses_unknown_ones(monkeypatch):
    from spacecraft_fdi.ros import fdi_node
    from spacecraft_fdi.ros.params import PARAMS

    values = {name: spec.default for name, spec in PARAMS.items()}
    values.update(eval_rate_hz=20.0, persistence_on=5, latch=True)
    config = fdi_node.make_config(values)
    assert (config.eval_rate_hz, config.persistence_on, config.latch) == (20.0, 5, True)
    # a node parameter meant for the core but without an FdiConfig field is an error, not
    # silently dropped
    monkeypatch.setattr(fdi_node, "CONFIG_PARAMS", (*fdi_node.CONFIG_PARAMS, "qos_depth"))
    with pytest.raises(ConfigError, match=r"parameter 'qos_depth': .*FdiConfig has no field"):
        fdi_node.make_config(values)


def test_log_write_errors_are_counted_not_fatal(tmp_path):
    """A BagError from the log (here: written after it was closed) is counted, the node goes on."""
    import rclpy
    from rclpy.context import Context
    from rclpy.lifecycle import TransitionCallbackReturn
    from rclpy.parameter import Parameter
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    from spacecraft_fdi.ros.fdi_node import FdiNode

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = FdiNode(context=ctx, parameter_overrides=[
            Parameter("log_path", value=str(tmp_path / "log.mcap"))])
        try:
            assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
            assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
            node.log.close()                      # every further write raises BagError
            node._on_input("gyro", Imu, serialize_message(Imu()))
            assert node.counters["received.gyro"] == 1
            assert node.counters["log_errors"] >= 1
        finally:
            node.close()
            node.destroy_node()
    finally:
        ctx.try_shutdown()


def test_params_file_bad_value_exits_with_message(tmp_path, ros_env):
    bad = tmp_path / "bad.yaml"
    bad.write_text("fdi_node:\n  ros__parameters:\n    max_staleness_s: -1.0\n")
    node = NodeProcess("spacecraft_fdi.ros.fdi_node", ["--params-file", str(bad)],
                       env=ros_env, log=tmp_path / "node.log")
    assert node.wait(60) == 2
    assert "fdi_node: error: fdi_node parameter 'max_staleness_s' = -1.0 out of range" \
        in node.text()


def test_missing_model_file_exits_with_message(tmp_path, ros_env):
    node = NodeProcess("spacecraft_fdi.ros.fdi_node",
                       ["-p", f"model:={tmp_path / 'nope.yaml'}"], env=ros_env,
                       log=tmp_path / "node.log")
    assert node.wait(60) == 2
    assert "parameter 'model': no such file" in node.text()


# -- a live node fed by a test publisher --------------------------------------------------------
@pytest.fixture
def feeder():
    from spacecraft_fdi.ros.convert import stream_classes
    from spacecraft_fdi.ros.qos import sensor_qos

    listener = Listener("test_feeder")
    pubs = {s: listener.node.create_publisher(c, f"/{s}", sensor_qos(reliable=True, depth=100))
            for s, c in stream_classes().items()}
    listener.pubs = pubs
    yield listener
    listener.close()


def _publish(feeder, stream, stamp_s, values):
    from spacecraft_fdi.ros.convert import sample_to_msg

    feeder.pubs[stream].publish(sample_to_msg(stream, stamp_s, values))


def _publish_all(feeder, k0, k1, *, dt=0.1, values=STREAM_VALUES):
    """One sample per stream per step, paced (~200 steps/s) like a fast simulator."""
    for k in range(k0, k1):
        for stream, vals in values.items():
            _publish(feeder, stream, k * dt, vals)
        feeder.spin(0.005)


def _publish_until(feeder, k0, predicate, what, *, timeout=60.0, dt=0.1, values=STREAM_VALUES):
    """Steps from ``k0`` on, one sample per stream each (paced like :func:`_publish_all`), until
    ``predicate()`` holds: on a loaded machine a best-effort subscription may lose samples of
    a burst, so the feed goes on until the node has shown what the test waits for, instead
    of counting on a fixed burst to get through. Returns the next step."""
    deadline = time.monotonic() + timeout
    k = k0
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:.0f} s waiting for {what} "
                        f"(published steps {k0}..{k - 1})")
        for stream, vals in values.items():
            _publish(feeder, stream, k * dt, vals)
        feeder.spin(0.005)
        k += 1
    return k


def _start(tmp_path, ros_env, feeder, **params):
    log = tmp_path / "fdi_log.mcap"
    node = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(log_path=log, params=params),
                       env=ros_env, log=tmp_path / "node.log")
    try:
        wait_matched(feeder, [*feeder.pubs.values(), *feeder.subs], timeout=60,
                     what="fdi_node subscriptions and publications")
    except BaseException:
        kill_quietly(node)
        raise
    return node, log


def test_a_live_message_with_trailing_bytes_is_refused_and_counted(tmp_path, ros_env, feeder):
    """Issue 23 finding 4, live: rclpy's deserialisation ignores bytes after the message; the
    node refuses such a buffer as the replay does (counted, warned), never decodes it."""
    from rclpy.serialization import serialize_message

    from spacecraft_fdi.ros.convert import sample_to_msg

    node, _log = _start(tmp_path, ros_env, feeder)
    try:
        k = _publish_until(feeder, 0, lambda: any(r["stamp"] >= 1.0 for r in feeder.isolation),
                           "outputs of the clean samples")
        raw = serialize_message(sample_to_msg("gyro", k * 0.1 + 0.05, (0.0, 0.0, 0.0))) \
            + bytes(16)
        for _ in range(3):
            feeder.pubs["gyro"].publish(raw)      # a serialized message, bytes as they are
            feeder.spin(0.05)
        feeder.spin_until(lambda: int(feeder.node_counters().get("conversion_errors", "0"))
                          >= 3, 30, "the node to count the three damaged gyro messages")
        assert node.stop(signal.SIGINT) == 0
    finally:
        kill_quietly(node)
    assert "16 bytes after the end of the sensor_msgs/msg/Imu" in node.text(), \
        node.text()[-2000:]


def test_nan_out_of_order_and_burst_are_counted_never_crash(tmp_path, ros_env, feeder):
    node, _log = _start(tmp_path, ros_env, feeder, qos_depth=50, diagnostics_period_s=0.0)
    try:
        k0 = _publish_until(feeder, 0, lambda: any(r["stamp"] >= 2.0 for r in feeder.isolation),
                            "outputs of the clean samples")
        _publish_all(feeder, k0, 40)        # at least 4 s of clean samples, as before
        k0 = max(k0, 40)
        # NaN gyro samples -> the residuals reading the gyro are INVALID, counted; then out
        # of order: a stamp far in the past on every stream. Best effort may lose a round
        # on a loaded machine, so rounds go on (as _publish_until) until the node counted
        # both (a run lost the one round it had: "timed out ... nan/out-of-order counters")
        nan = dict(STREAM_VALUES, gyro=(math.nan, 0.0, 0.0))

        def counted_both() -> bool:     # four out of order: one per stream, as many rounds
            c = feeder.node_counters()  # as best effort needs (a run lost one: 3 of 4)
            return int(c.get("core.out_of_order", "0")) >= 4 and \
                c.get("core.nan_samples", "0") != "0"

        rounds = []
        deadline = time.monotonic() + 60.0
        while not counted_both():
            if time.monotonic() > deadline:
                pytest.fail("timed out after 60 s waiting for nan/out-of-order counters in "
                            f"the node status ({len(rounds)} rounds)")
            rounds.append(k0)
            _publish_all(feeder, k0, k0 + 5, values=nan)
            for stream, vals in STREAM_VALUES.items():
                _publish(feeder, stream, 0.05, vals)
            _publish_all(feeder, k0 + 5, k0 + 20)
            k0 += 20
            until = time.monotonic() + 3.0
            while time.monotonic() < until and not counted_both():
                feeder.spin(0.05)
        invalid = [r for r in feeder.isolation
                   if any(k * 0.1 <= r["stamp"] <= k * 0.1 + 0.5 for k in rounds)]
        assert invalid and any("INVALID" in r["states"].values() for r in invalid)
        assert int(feeder.node_counters()["core.out_of_order"]) >= 4
        assert node.alive()
        assert "input warnings (counts)" in node.text()

        # bounded queues: best-effort KEEP_LAST subscription (DDS discovery does not carry the
        # depth: the node reports it), the node holds no queue of its own
        from rclpy.qos import ReliabilityPolicy

        infos = [i for i in feeder.node.get_subscriptions_info_by_topic("/gyro")
                 if i.node_name == "fdi_node"]
        assert [i.qos_profile.reliability for i in infos] == [ReliabilityPolicy.BEST_EFFORT]
        assert feeder.node_counters()["qos_depth"] == "50"
        # bursts far faster than the evaluation rate (1 kHz stamps, no spinning between)
        rss = []
        start = k0 * 0.1
        for _burst in range(3):
            for k in range(3000):
                _publish(feeder, "gyro", start + k * 0.001, (0.0, 0.0, 0.0))
            start += 3.5
            _publish_all(feeder, round(start * 10), round(start * 10) + 5)
            start += 0.5
            feeder.spin_until(lambda s=start: any(r["stamp"] >= s - 1.1
                                                  for r in feeder.isolation), 60,
                              "the node to catch up after a burst")
            rss.append(int(feeder.node_counters()["rss_kib"]))
        assert node.alive()
        assert rss[2] - rss[1] < 20_000, f"resident memory grows with bursts: {rss} KiB"
        received = int(feeder.node_counters()["received.gyro"])
        assert 0 < received <= k0 + 5 + 1 + 15 + 3 * (3000 + 5)
    finally:
        rc = node.stop(signal.SIGINT)
    assert rc == 0, node.text()[-3000:]


def test_reliable_input_subscriptions(tmp_path, ros_env, feeder):
    """qos_reliability:=reliable: the four input subscriptions are reliable (they match the
    feeder's reliable publishers), the log records that QoS, and the node runs on them."""
    from rclpy.qos import ReliabilityPolicy

    node, log = _start(tmp_path, ros_env, feeder, qos_reliability="reliable", qos_depth=100)
    try:
        for topic in ("/gyro", "/uv_sensor", "/wheels", "/torque_cmd"):
            def infos(topic=topic):
                return [i for i in feeder.node.get_subscriptions_info_by_topic(topic)
                        if i.node_name == "fdi_node"]
            # the graph cache of the feeder may lag the node's subscription: wait for it
            feeder.spin_until(lambda: bool(infos()), 10, f"fdi_node's {topic} subscription")
            assert [i.qos_profile.reliability for i in infos()] == [ReliabilityPolicy.RELIABLE]
        _publish_all(feeder, 0, 30)
        feeder.spin_until(lambda: any(r["stamp"] >= 2.0 for r in feeder.isolation), 30,
                          "outputs")
        assert node.stop(signal.SIGINT) == 0, node.text()[-3000:]
    finally:
        kill_quietly(node)
    gyro = [c for c in _summary(log).channels.values() if c.topic == "/gyro"]
    assert "reliability: reliable" in gyro[0].metadata["offered_qos_profiles"]


def _summary(path: Path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return make_reader(f).get_summary()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_log_is_finalized_on_signal(tmp_path, ros_env, feeder, sig):
    from rosbags.highlevel import AnyReader

    node, log = _start(tmp_path, ros_env, feeder)
    try:
        k = _publish_until(feeder, 0, lambda: any(r["stamp"] >= 2.0 for r in feeder.isolation),
                           "outputs")
        # the node's diagnostics status comes at its own rate: wait for one that counted
        # the gyro (a run under load had the outputs before the first status)
        _publish_until(feeder, k, lambda: "received.gyro" in feeder.node_counters(),
                       "the node's diagnostics counters")
        counted = feeder.node_counters()
        assert node.stop(sig) == 0, node.text()[-3000:]
    finally:
        kill_quietly(node)
    # a clean shutdown message: the log's fate is said while the context is still valid
    # (fdi_node handles the signals itself), never "Failed to publish log message to rosout"
    assert "finalised" in node.text() and "Failed to publish" not in node.text(), \
        node.text()[-2000:]

    summary = _summary(log)             # mcap: summary + statistics present
    assert summary is not None and summary.statistics.message_count > 0
    topics = {c.topic for c in summary.channels.values()}
    assert {"/gyro", "/uv_sensor", "/wheels", "/torque_cmd", "/fdi/residuals", "/fdi/states",
            "/fdi/flags", "/fdi/isolation", "/fdi/thresholds", "/diagnostics"} <= topics
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    with AnyReader([log]) as reader:     # rosbags: types from the embedded ros2msg schemas
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, _t, raw in reader.messages(
                connections=[c for c in reader.connections if c.topic == "/diagnostics"]):
            msg = reader.deserialize(raw, conn.msgtype)
            assert msg.status[0].name == "fdi_node: components/gyro1"
            break
    assert types["/fdi/residuals"] == "std_msgs/msg/Float64MultiArray"
    assert types["/diagnostics"] == "diagnostic_msgs/msg/DiagnosticArray"
    assert counts["/gyro"] >= int(counted["received.gyro"]) >= 1


def _chunked_counts(path: Path) -> dict[str, int]:
    """Messages per topic in the complete chunks of an MCAP being (or no longer) written,
    read sequentially with mcap's NonSeekingReader (the recovery path after SIGKILL)."""
    from mcap.reader import NonSeekingReader

    topics: dict[str, int] = {}
    with open(path, "rb") as f:
        try:
            for _schema, channel, _message in NonSeekingReader(f).iter_messages(
                    log_time_order=False):
                topics[channel.topic] = topics.get(channel.topic, 0) + 1
        except Exception:  # noqa: BLE001 - the truncated tail after the last chunk
            pass
    return topics


def test_bag_writer_flush_ends_the_chunk_and_is_idempotent(tmp_path):
    from sensor_msgs.msg import Imu

    from spacecraft_fdi.bag import BagWriter, read_bag

    path = tmp_path / "flush.mcap"
    bag = BagWriter(path)
    for k in range(5):
        bag.write("/gyro", Imu(), k)
    assert _chunked_counts(path) == {}          # still in the chunk being built
    bag.flush()
    size = path.stat().st_size
    assert _chunked_counts(path) == {"/gyro": 5}
    bag.flush()                                  # nothing new: nothing written
    assert path.stat().st_size == size
    bag.write("/gyro", Imu(), 5)
    bag.close()
    bag.flush()                                  # closed: a no-op
    assert sum(1 for m in read_bag(path) if m.topic == "/gyro") == 6


def test_sigkill_log_keeps_completed_chunks(tmp_path, ros_env, feeder):
    node, log = _start(tmp_path, ros_env, feeder, log_chunk_size_kb=4,
                       log_flush_period_s=0.2, qos_depth=100)
    try:
        _publish_all(feeder, 0, 100)
        feeder.spin_until(lambda: any(r["stamp"] >= 9.0 for r in feeder.isolation), 30,
                          "outputs")
        # inputs stopped: the node's status (sent with its STALE ticks) reports what it got
        n_diag = len(feeder.diagnostics)
        feeder.spin_until(lambda: len(feeder.diagnostics) >= n_diag + 2, 20, "STALE ticks")
        received = int(feeder.node_counters()["received.gyro"])
        # the flush timer ends the chunk in progress: wait until the file on disk holds every
        # received /gyro message in complete chunks, then kill
        wait_for(lambda: _chunked_counts(log).get("/gyro", 0) == received, 20,
                 interval=0.1, what=f"{received} /gyro messages in complete chunks of {log}")
    finally:
        node.send(signal.SIGKILL)
        node.wait(20)
    from mcap.exceptions import McapError

    try:                                # no summary/footer: the writer never finished
        summary = _summary(log)
    except McapError:
        summary = None
    assert summary is None
    topics = _chunked_counts(log)
    assert received >= 10
    assert topics.get("/gyro", 0) == received, topics
    assert topics.get("/fdi/isolation", 0) >= received - 5, topics
    from spacecraft_fdi.bag import read_bag

    assert sum(1 for m in read_bag(log) if m.topic == "/gyro") == topics["/gyro"]


def test_log_split_and_max_files(tmp_path, ros_env, feeder):
    from spacecraft_fdi.bag import read_bag

    node, log = _start(tmp_path, ros_env, feeder, log_split_size_mb=0.02, log_max_files=3,
                       log_chunk_size_kb=4, qos_depth=100)
    try:
        _publish_until(feeder, 0, lambda: any(r["stamp"] >= 14.0 for r in feeder.isolation),
                       "outputs")
        assert node.stop(signal.SIGINT) == 0, node.text()[-3000:]
    finally:
        kill_quietly(node)
    # a split log is a rosbag2 bag directory fdi_log/ (fdi_log_<i>.mcap + metadata.yaml)
    bag = tmp_path / "fdi_log"
    parts = sorted(bag.glob("fdi_log_*.mcap"), key=lambda p: int(p.stem.split("_")[-1]))
    assert not log.exists() and len(parts) == 3, parts       # oldest parts deleted
    listed = yaml.safe_load((bag / "metadata.yaml").read_text())
    assert sorted(listed["rosbag2_bagfile_information"]["relative_file_paths"]) == \
        sorted(p.name for p in parts)
    assert int(parts[0].stem.split("_")[-1]) >= 1
    for part in parts:                                         # each part is complete
        summary = _summary(part)
        assert summary is not None and summary.statistics.message_count > 0
        assert part.stat().st_size < 0.02 * 1024 * 1024 + 64 * 1024
    assert any(m.topic == "/fdi/isolation" for m in read_bag(parts))


# -- unknown parameters, log file choice ---------------------------------------------------------
def _refuse(overrides: dict) -> None:
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from spacecraft_fdi.ros.params import declare_all, node_params, refuse_unknown

    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("fdi_node", context=ctx, parameter_overrides=[
        Parameter(k, value=v) for k, v in overrides.items()])
    try:
        declare_all(node, node_params())
        refuse_unknown(node)
    finally:
        node.destroy_node()
        ctx.try_shutdown()


@pytest.mark.parametrize(("overrides", "match"), [
    ({"log_pth": "x.mcap"}, r"^unknown parameter 'log_pth' \(did you mean 'log_path'\?\)$"),
    ({"topics.gyroo": "/imu"}, r"^unknown parameter 'topics.gyroo' \(did you mean 'topics.gyro'"),
    ({"zzz_qqq": 1}, r"^unknown parameter 'zzz_qqq' \(parameters: see `ros2 param list"),
    ({"eval_rate": 5.0, "lag_path": "x"},
     r"^unknown parameter 'eval_rate' \(did you mean 'eval_rate_hz'\?\); 1 more unknown: "
     r"lag_path$"),
])
def test_unknown_parameter_refused_with_nearest_name(overrides, match):
    with pytest.raises(ConfigError, match=match):
        _refuse(overrides)


def test_rclpy_parameters_stay_valid():
    _refuse({"use_sim_time": True, "start_type_description_service": False,
             "eval_rate_hz": 20.0})


def test_unknown_parameter_exits_2_with_one_line(tmp_path, ros_env):
    node = NodeProcess("spacecraft_fdi.ros.fdi_node", ["-p", "log_pth:=x.mcap"], env=ros_env,
                       log=tmp_path / "node.log")
    assert node.wait(60) == 2
    lines = node.text().strip().splitlines()
    assert lines == ["fdi_node: error: unknown parameter 'log_pth' (did you mean 'log_path'?)"]


def test_a_topic_parameter_of_another_models_stream_is_refused_naming_the_interface(
        tmp_path, ros_env):
    """The probe's params file (topics.gyro ...) given to a node running another model: one
    line naming the interface and its streams, not a silent extra subscription."""
    model = ROOT / "config" / "models" / "skewed_gyros.yaml"
    node = NodeProcess("spacecraft_fdi.ros.fdi_node",
                       ["-p", f"model:={model}", "-p", "topics.gyro:=/gyro"], env=ros_env,
                       log=tmp_path / "node.log")
    assert node.wait(60) == 2
    (line,) = node.text().strip().splitlines()
    assert line.startswith("fdi_node: error: unknown parameter 'topics.gyro': interface "
                           "skewed_gyros (")
    assert "has no stream 'gyro' (streams: gyro_bus, star_tracker, torque_cmd)" in line


def test_sim_node_refuses_unknown_parameter(tmp_path, ros_env):
    node = NodeProcess("spacecraft_fdi.ros.sim_node", ["-p", "real_time_factr:=5.0"],
                       env=ros_env, log=tmp_path / "sim.log")
    assert node.wait(60) == 2
    assert node.text().strip().splitlines() == [
        "sim_node: error: unknown parameter 'real_time_factr' (did you mean "
        "'real_time_factor'?)"]


def test_failing_log_is_error_status_and_exit_0(tmp_path, ros_env, feeder):
    """log_path:=/dev/full: every chunk write fails (ENOSPC); the node status says ERROR with
    the reason, the FDI goes on, and SIGINT still exits 0 saying the log was not finalised."""
    from diagnostic_msgs.msg import DiagnosticStatus

    node = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(
        log_path=Path("/dev/full"), params={"log_chunk_size_kb": 1, "diagnostics_period_s": 0.0,
                                            "qos_depth": 100}),
        env=ros_env, log=tmp_path / "node.log")
    try:
        wait_matched(feeder, [*feeder.pubs.values(), *feeder.subs], timeout=60,
                     what="fdi_node subscriptions and publications")
        _publish_all(feeder, 0, 60)
        feeder.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR
                                      for s in feeder.statuses("fdi_node: node")), 30,
                          "the node status to turn ERROR")
        status = [s for s in feeder.statuses("fdi_node: node")
                  if s.level == DiagnosticStatus.ERROR][-1]
        assert status.message.startswith("log failing: ") and "No space" in status.message
        feeder.spin_until(lambda: any(r["stamp"] >= 5.0 for r in feeder.isolation), 30,
                          "outputs after the log failed (the FDI goes on)")
        rc = node.stop(signal.SIGINT)
    finally:
        kill_quietly(node)
    assert rc == 0, node.text()[-3000:]
    assert "Traceback" not in node.text()
    assert "MCAP log /dev/full NOT finalised" in node.text()


def test_docs_parameter_table_matches_the_descriptors():
    """docs/ros.md's fdi_node table lists exactly PARAMS, with each default and when it is
    writable."""
    import re

    from spacecraft_fdi.ros.params import _WRITABLE_WORDS, PARAMS

    text = (ROOT / "docs" / "ros.md").read_text()
    section = text.split("## Parameters", 1)[1].split("\n## ", 1)[0]
    rows = {m.group(1): m.groups()[1:] for m in re.finditer(
        r"^\| `([\w.]+)` \|([^|]*)\|([^|]*)\|[^|]*\|([^|]*)\|", section, re.M)}
    assert set(rows) == set(PARAMS)
    kinds = {bool: "bool", int: "int", float: "double", str: "string"}
    for name, spec in PARAMS.items():
        kind, default, writable = (c.strip() for c in rows[name])
        assert kind == kinds[type(spec.default)], name
        shown = default.strip("`").replace("\"", "")
        expected = str(spec.default).lower() if isinstance(spec.default, bool) else \
            str(spec.default)
        assert shown == expected or float(shown.replace(" ", "")) == spec.default, name
        assert writable == _WRITABLE_WORDS[spec.read_at], name


def test_unknown_executor_choice_is_refused(monkeypatch):
    from spacecraft_fdi.ros.fdi_node import EXECUTOR_ENV, make_executor

    monkeypatch.setenv(EXECUTOR_ENV, "threads")
    with pytest.raises(ConfigError, match=r"SPACECRAFT_FDI_EXECUTOR='threads': expected "
                                          r"'events' or 'single'"):
        make_executor()

