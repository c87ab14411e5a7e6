# SPDX-License-Identifier: Apache-2.0
"""fdi_node's MCAP log as rosbag2 records it (issue 13) and as a lossless, safe log (issue 16).

Real rclpy over DDS (fdi_node and sim_node as processes), real MCAP files read back with the
independent ``rosbags`` reader (which also checks each channel's type hash against the embedded
message definitions) and with ``mcap``:

* each channel's ``offered_qos_profiles`` is what the publisher offered (discovered for inputs,
  the node's own for outputs: ``/fdi/thresholds`` transient-local), plus the ``rosbag2``
  metadata record; an existing log is kept (numbered name, said in the node's log);
* a split log is a rosbag2 bag directory that ``rosbags.rosbag2.Reader`` reads completely;
* the lossless setup (reliable at both ends, x50, logging on) receives and logs every sample,
  nothing dropped by the log's queue;
* the writer thread: queue overflow counted, never blocking; a failing log (``/dev/full``, a
  file-size limit hit mid-run) becomes a state with the count of messages that reached disk.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hil_tools import Listener, NodeProcess, fdi_node_args, kill_quietly, wait_matched

from spacecraft_fdi.errors import BagError

STREAM_VALUES = {"gyro": (0.0, 0.0, 0.0), "uv_sensor": (0.0, 0.0), "wheels": (0.0, 0.0, 0.0),
                 "torque_cmd": (0.0, 0.0, 0.0)}
INPUTS = ("/gyro", "/uv_sensor", "/wheels", "/torque_cmd")
INFINITE = {"sec": 9223372036, "nsec": 854775807}


# -- pure functions -------------------------------------------------------------------------------
def test_qos_profiles_yaml_is_rosbag2_v9_block_yaml():
    from spacecraft_fdi.bag.writer import parse_qos_profiles, qos_profiles_yaml

    text = qos_profiles_yaml([{
        "history": "unknown", "depth": 0, "reliability": "reliable",
        "durability": "transient_local", "deadline": 2**63 - 1, "lifespan": (1, 500),
        "liveliness": "automatic", "liveliness_lease_duration": {"sec": 0, "nsec": 0},
        "avoid_ros_namespace_conventions": False}])
    assert text.splitlines()[:7] == [
        "- history: unknown", "  depth: 0", "  reliability: reliable",
        "  durability: transient_local", "  deadline:", "    sec: 9223372036",
        "    nsec: 854775807"]
    back = parse_qos_profiles(text)[0]
    assert back["lifespan"] == {"sec": 1, "nsec": 500}
    assert back["avoid_ros_namespace_conventions"] is False
    with pytest.raises(BagError, match=r"offered_qos_profiles: profile .* lacks \['depth'"):
        qos_profiles_yaml([{"history": "keep_last"}])


def test_log_target_maps_log_path_and_never_overwrites(tmp_path):
    from spacecraft_fdi.ros.logger import log_target

    log = tmp_path / "fdi_log.mcap"
    assert log_target(log, split=False, overwrite=False).path == log
    split = log_target(log, split=True, overwrite=False)
    assert (split.path, split.directory) == (tmp_path / "fdi_log", True)
    assert log_target(f"{tmp_path}/bag/", split=False, overwrite=False).directory
    log.write_bytes(b"old")
    kept = log_target(log, split=False, overwrite=False)
    assert kept.path == tmp_path / "fdi_log-1.mcap"
    assert "fdi_log.mcap exists: logging to the file" in kept.notice
    assert "log_overwrite:=true" in kept.notice
    assert log_target(log, split=False, overwrite=True).path == log
    (tmp_path / "fdi_log").mkdir()
    (tmp_path / "fdi_log-1").mkdir()
    assert log_target(log, split=True, overwrite=False).path == tmp_path / "fdi_log-2"
    dev = log_target("/dev/full", split=False, overwrite=False)     # a device is not renamed
    assert (dev.path, dev.notice) == (Path("/dev/full"), None)
    with pytest.raises(BagError, match="log_path: empty"):
        log_target("  ", split=False, overwrite=False)


# -- the logger's writer thread ------------------------------------------------------------------
def _imu_bytes() -> bytes:
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    return serialize_message(Imu())


def test_queue_overflow_is_counted_and_never_blocks(tmp_path):
    from spacecraft_fdi.ros.logger import McapLogger

    log = McapLogger(tmp_path / "q.mcap", queue_size=10)
    log.add_topic("/gyro", "sensor_msgs/msg/Imu")
    data = _imu_bytes()
    assert log.wait_idle()
    with log._bag._lock:                 # the disk "hangs": the writer thread waits on it
        log.write("/gyro", data, log_time_ns=0)
        from conftest import wait_for

        wait_for(lambda: log.queued == 0, 10, what="the writer thread to take the message")
        for k in range(1, 100):          # returns at once although nothing is written
            log.write("/gyro", data, log_time_ns=k)
        assert log.queued == 10 and log.dropped == 89
    log.close()
    assert log.counters()["log_dropped"] == 89 and log.counters()["log_state"] == "closed"
    assert log.messages_on_disk == 11
    assert "11 messages on disk; 89 dropped (queue full)" in log.summary()
    from spacecraft_fdi.bag import read_bag

    assert [m.log_time_ns for m in read_bag(tmp_path / "q.mcap")] == list(range(11))
    with pytest.raises(BagError, match=r"q\.mcap: write to a closed log \(topic '/gyro'\)"):
        log.write("/gyro", data, log_time_ns=1)
    with pytest.raises(BagError, match=r"topic '/nope' was not declared"):
        log.write("/nope", data, log_time_ns=1)
    with pytest.raises(BagError, match="queue_size must be >= 1"):
        McapLogger(tmp_path / "z.mcap", queue_size=0)


def test_dev_full_log_fails_as_a_state(tmp_path):
    from spacecraft_fdi.ros.logger import McapLogger

    log = McapLogger("/dev/full", chunk_size=1024)
    log.add_topic("/gyro", "sensor_msgs/msg/Imu")
    for k in range(50):
        log.write("/gyro", _imu_bytes(), log_time_ns=k)
    log.close()                          # never raises
    assert log.failed and "No space left on device" in log.error
    assert log.messages_on_disk == 0 and log.lost > 0
    assert log.summary().startswith("MCAP log /dev/full FAILED (OSError: No space left on device)"
                                    ": 0 messages reached disk before the error")
    assert log.counters()["log_state"] == "FAILED"


_FSIZE_CHILD = r"""
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu
from spacecraft_fdi.ros.logger import McapLogger
log = McapLogger(sys.argv[1], chunk_size=4096, compression="none")
log.add_topic("/gyro", "sensor_msgs/msg/Imu")
data = serialize_message(Imu())
for k in range(2000):
    log.write("/gyro", data, log_time_ns=k)
    if k % 100 == 0:
        log.wait_idle()
log.close()
print(log.messages_on_disk, log.lost, log.error, flush=True)
print(log.summary(), flush=True)
"""


@pytest.mark.slow
def test_disk_full_mid_run_keeps_what_reached_disk(tmp_path, ros_env):
    """A file-size limit (as a disk filling up) hit mid-run: the log stops, says how many
    messages reached disk, and those are readable (sequential reader, no summary)."""
    path = tmp_path / "full.mcap"
    out = subprocess.run([sys.executable, "-c", _FSIZE_CHILD, str(path)], env=ros_env,
                         capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    first, summary = out.stdout.strip().splitlines()[-2:]
    on_disk, lost, *error = first.split(" ", 2)
    assert int(on_disk) > 50 and int(lost) > 0 and "File too large" in error[0]
    assert summary.startswith(f"MCAP log {path} FAILED (OSError: File too large): "
                              f"{on_disk} messages reached disk before the error")
    from spacecraft_fdi.bag import read_bag

    assert sum(1 for _ in read_bag(path)) >= int(on_disk)


# -- fdi_node over DDS -----------------------------------------------------------------------------
@pytest.fixture
def feeder():
    """Publishers of the four inputs with a distinctive QoS (reliable, depth 7, lifespan 30 s).

    The lifespan was 3 s: under load (load average ~5 on 2 cores) fdi_node did not take every
    sample from its reader queue within 3 s, DDS expired them, and the log held 24 of 30
    (issue 24). 30 s is as distinctive in the recorded QoS and leaves the node time."""
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from spacecraft_fdi.ros.convert import stream_classes

    listener = Listener("log_feeder")
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=7,
                     reliability=ReliabilityPolicy.RELIABLE, lifespan=Duration(seconds=30))
    listener.pubs = {s: listener.node.create_publisher(c, f"/{s}", qos)
                     for s, c in stream_classes().items()}
    yield listener
    listener.close()


def _publish_all(feeder, k0: int, k1: int) -> None:
    """Publish steps k0..k1-1, after each step from the fourth on waiting until the node's
    outputs reached 3 steps back: at most 4 samples per topic are ever unacknowledged, and the
    writers keep the last 7, so a reliable writer never overwrites a sample the node has not
    taken, on any machine load (issue 24 item 6). Waiting only every 5 steps let 8 be in
    flight: under load the oldest was overwritten and the log held 27 of 30."""
    from spacecraft_fdi.ros.convert import sample_to_msg

    for k in range(k0, k1):
        for stream, vals in STREAM_VALUES.items():
            feeder.pubs[stream].publish(sample_to_msg(stream, k * 0.1, vals))
        feeder.spin(0.005)
        if k - k0 >= 3:
            due = (k - 3) * 0.1 - 0.05
            feeder.spin_until(lambda due=due: bool(feeder.isolation) and
                              feeder.isolation[-1]["stamp"] >= due, 60,
                              "fdi_node to keep up with the feeder")


def _start(tmp_path, ros_env, feeder, log: Path, **params) -> NodeProcess:
    node = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(log_path=log, params=params),
                       env=ros_env, log=tmp_path / "node.log")
    try:
        wait_matched(feeder, [*feeder.pubs.values(), *feeder.subs], timeout=60,
                     what="fdi_node subscriptions and publications")
    except BaseException:
        kill_quietly(node)
        raise
    return node


def _run(tmp_path, ros_env, feeder, log: Path, steps: int, sig=signal.SIGINT,
         **params) -> NodeProcess:
    node = _start(tmp_path, ros_env, feeder, log, **params)
    try:
        _publish_all(feeder, 0, steps)
        last = (steps - 1) * 0.1 - 0.05
        feeder.spin_until(lambda: any(r["stamp"] >= last for r in feeder.isolation), 60,
                          "the outputs of every sample")
        rc = node.stop(sig)
    finally:
        kill_quietly(node)
    assert rc == 0, node.text()[-3000:]
    return node


@pytest.mark.slow
@pytest.mark.ros
def test_log_records_offered_qos_and_rosbag2_metadata(tmp_path, ros_env, feeder):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import QosDurability, QosHistory, QosReliability

    asked = tmp_path / "fdi_log.mcap"
    asked.write_bytes(b"an older log")                     # kept: the node numbers its log
    node = _run(tmp_path, ros_env, feeder, asked, 30, qos_reliability="reliable")
    log = tmp_path / "fdi_log-1.mcap"
    assert asked.read_bytes() == b"an older log"
    assert f"log_path {asked} exists: logging to the file {log} instead" in node.text()
    with AnyReader([log]) as reader:    # checks every type hash against the embedded schema
        conns = {c.topic: c for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert sum(1 for _ in reader.messages()) == sum(counts.values())
    for topic in INPUTS:                # as the feeder offered it (DDS discovery: no depth)
        (qos,) = conns[topic].ext.offered_qos_profiles
        assert qos.reliability == QosReliability.RELIABLE
        assert qos.durability == QosDurability.VOLATILE
        # the feeder's 30 s, as discovery reports it: once, at load 13, 29 s and a fraction
        # (Fast DDS's discovery data, not this package's conversion, which is integer ns)
        assert 29.0 < qos.lifespan.sec + qos.lifespan.nsec * 1e-9 <= 30.0, qos.lifespan
        assert (qos.history, qos.depth) == (QosHistory.UNKNOWN, 0)
        assert counts[topic] == 30
    (thr,) = conns["/fdi/thresholds"].ext.offered_qos_profiles
    assert thr.durability == QosDurability.TRANSIENT_LOCAL
    assert (thr.history, thr.depth, thr.reliability) == (QosHistory.KEEP_LAST, 1,
                                                         QosReliability.RELIABLE)
    (res,) = conns["/fdi/residuals"].ext.offered_qos_profiles
    assert res.durability == QosDurability.VOLATILE and res.depth == 10
    with open(log, "rb") as f:
        reader = make_reader(f)
        records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        hashes = {c.topic: c.metadata["topic_type_hash"]
                  for c in reader.get_summary().channels.values()}
    assert all(hashes[t].startswith("RIHS01_") for t in (*INPUTS, "/fdi/thresholds")), hashes
    assert records and records[-1].metadata["ROS_DISTRO"] == "jazzy"
    final = yaml.safe_load(records[-1].metadata["serialized_metadata"])
    assert final["version"] == 9 and final["message_count"] == sum(counts.values())
    assert f"MCAP log {log} finalised: {sum(counts.values())} messages on disk" in node.text()


@pytest.mark.slow
@pytest.mark.ros
def test_split_log_is_a_rosbag2_directory(tmp_path, ros_env, feeder):
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import QosDurability
    from rosbags.rosbag2 import Reader

    # reliable at both ends: a best-effort reader may lose samples of the depth-7 writer on
    # a loaded machine, and the test counts every one (it failed so under the full suite)
    node = _run(tmp_path, ros_env, feeder, tmp_path / "fdi_log.mcap", 150, sig=signal.SIGTERM,
                log_split_size_mb=0.02, log_chunk_size_kb=4, qos_depth=200,
                qos_reliability="reliable")
    bag = tmp_path / "fdi_log"
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    parts = sorted(p.name for p in bag.glob("fdi_log_*.mcap"))
    assert len(parts) >= 3 and sorted(meta["relative_file_paths"]) == parts
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert [f["path"] for f in meta["files"]] == meta["relative_file_paths"]
    assert sum(f["message_count"] for f in meta["files"]) == meta["message_count"]
    with Reader(bag) as reader:
        topics = {c.topic: c for c in reader.connections}
        read = sum(1 for _ in reader.messages())
        assert read == reader.message_count == meta["message_count"]
    assert all(topics[t].msgcount == 150 for t in INPUTS)
    assert all(topics[t].digest.startswith("RIHS01_") for t in (*INPUTS, "/fdi/thresholds"))
    with AnyReader([bag]) as reader:     # checks each type hash against the embedded schema
        assert sum(1 for _ in reader.messages()) == read
    (thr,) = topics["/fdi/thresholds"].ext.offered_qos_profiles
    assert thr.durability == QosDurability.TRANSIENT_LOCAL
    assert f"MCAP log {bag} finalised: {read} messages on disk in {len(parts)} files" \
        in node.text()


@pytest.mark.slow
@pytest.mark.ros
def test_lossless_setup_at_x50_with_logging_loses_nothing(tmp_path, ros_env):
    """Reliable QoS at both ends (nodes' default depths), x50, logging on: 3000 samples per
    stream published, 3000 received and logged, nothing dropped by the log's queue (issue 16
    measured 2551 of 3000)."""
    from mcap.reader import make_reader

    log = tmp_path / "fdi_log.mcap"
    fdi = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(log_path=log, params={
        "qos_reliability": "reliable", "input_timeout_s": 2.0, "diagnostics_period_s": 0.0}),
        env=ros_env, log=tmp_path / "fdi.log")
    sim = NodeProcess("spacecraft_fdi.ros.sim_node", [
        "-p", "scenario:=nominal", "-p", "duration:=300.0", "-p", "real_time_factor:=50.0",
        "-p", "wait_for_subscribers:=1", "-p", "wait_timeout:=90.0",
        "-p", "publish_truth:=false", "-p", "qos_reliability:=reliable"],
        env=ros_env, log=tmp_path / "sim.log")
    listener = Listener("lossless_listener")
    try:
        assert sim.wait(timeout=240) == 0, sim.text()[-3000:]
        # every input handled and every stream STALE: the node has drained its history
        listener.spin_until(
            lambda: bool(listener.isolation)
            and all(v == "STALE" for v in listener.isolation[-1]["streams"].values()), 120,
            "fdi_node to report every stream STALE after the simulator ended")
        listener.spin_until(lambda: listener.node_counters().get("received.gyro") == "3000",
                            30, "the node status with the final counts")
        counters = listener.node_counters()
        assert fdi.stop(signal.SIGINT) == 0, fdi.text()[-3000:]
    finally:
        kill_quietly(fdi, sim)
        listener.close()
    assert all(counters[f"received.{s}"] == "3000" for s in STREAM_VALUES), counters
    assert counters["log_dropped"] == "0" and counters["log_lost"] == "0"
    assert counters["qos_depth"] == "5000"
    with open(log, "rb") as f:
        summary = make_reader(f).get_summary()
    per_topic = {c.topic: summary.statistics.channel_message_counts.get(cid, 0)
                 for cid, c in summary.channels.items()}
    assert all(per_topic[t] == 3000 for t in INPUTS), per_topic


def test_remove_old_parts_touches_only_the_bag(tmp_path):
    from spacecraft_fdi.ros.logger import McapLogger

    bag = tmp_path / "run"
    bag.mkdir()
    for name in ("run_0.mcap", "run_7.mcap", "metadata.yaml", "notes.txt"):
        (bag / name).write_text("old")
    log = McapLogger(tmp_path / "run.mcap", split_size_bytes=1 << 20, overwrite=True)
    log.add_topic("/gyro", "sensor_msgs/msg/Imu")
    log.write("/gyro", _imu_bytes(), log_time_ns=1)
    log.close()
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "notes.txt", "run_0.mcap"]
    assert (bag / "notes.txt").read_text() == "old"
    assert os.path.getsize(bag / "run_0.mcap") > 100
