# SPDX-License-Identifier: Apache-2.0
"""MCAP bags: our writer read back by rosbags (independent reader), our reader on rosbags'
bags, rotation, idempotent close, truncated files; conversions both ways."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from spacecraft_fdi.bag import BagWriter, bag_topics, read_bag, ros2msg_schema
from spacecraft_fdi.errors import BagError, MessageError
from spacecraft_fdi.ros.convert import msg_to_sample, msg_to_truth, sample_to_msg, truth_to_msg
from spacecraft_fdi.ros.simbag import write_sim_bag
from spacecraft_fdi.sim import Simulator, load_scenario, load_sim_config, simulate

TOPICS = {
    "/gyro": "sensor_msgs/msg/Imu",
    "/uv_sensor": "geometry_msgs/msg/Vector3Stamped",
    "/wheels": "sensor_msgs/msg/JointState",
    "/torque_cmd": "geometry_msgs/msg/Vector3Stamped",
    "/truth/angular_velocity": "geometry_msgs/msg/Vector3Stamped",
    "/truth/attitude": "geometry_msgs/msg/Vector3Stamped",
    "/truth/wheels": "sensor_msgs/msg/JointState",
    "/truth/faults": "diagnostic_msgs/msg/DiagnosticArray",
}


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("bag") / "case3.mcap"
    sim = Simulator(load_sim_config(), load_scenario("case3"), duration=5.0)
    write_sim_bag(path, sim)
    return path


def test_rosbags_reads_our_bag_with_the_right_types_and_counts(sim_bag):
    from rosbags.highlevel import AnyReader

    with AnyReader([sim_bag]) as reader:
        found = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        assert {t: m for t, (m, _n) in found.items()} == TOPICS
        assert all(n == 50 for t, (_m, n) in found.items() if t != "/truth/faults")
        assert found["/truth/faults"][1] == 5
        first = {}
        for conn, log_time, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            first.setdefault(conn.topic, (log_time, msg))
    log_time, imu = first["/gyro"]
    assert log_time == 0 and imu.header.stamp.sec == 0
    assert imu.orientation_covariance[0] == -1.0
    assert list(first["/wheels"][1].name) == ["wheel1", "wheel2", "wheel3"]


def test_mcap_ros2_decodes_every_message_of_our_bag(sim_bag):
    """A second independent reader: Foxglove's ``mcap_ros2`` decoder (the rosdep key
    ``mcap-ros2-support``, which is also what installs ``mcap`` on a ROS install) decodes every
    message from the bag's embedded ``ros2msg`` schemas alone, with the same values as rclpy."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from spacecraft_fdi.ros.convert import msg_to_sample as sample_of

    counts: dict[str, int] = {}
    gyro: list[tuple[float, ...]] = []
    with open(sim_bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _message, decoded in reader.iter_decoded_messages():
            assert schema is not None and schema.encoding == "ros2msg"
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/gyro":
                v = decoded.angular_velocity
                gyro.append((v.x, v.y, v.z))
    assert counts == {t: (5 if t == "/truth/faults" else 50) for t in TOPICS}
    ours = [sample_of("gyro", m.message, topic=m.topic)[1]
            for m in read_bag(sim_bag, topics=["/gyro"])]
    assert gyro == [tuple(v) for v in ours]


def test_our_reader_returns_the_simulated_samples(sim_bag):
    ref = simulate(load_sim_config(), load_scenario("case3"), duration=5.0)
    got: dict[str, list] = {}
    for m in read_bag(sim_bag, topics=["/gyro", "/wheels"]):
        stream = m.topic.strip("/")
        stamp, values = msg_to_sample(stream, m.message, topic=m.topic)
        assert round(stamp * 1e9) == m.log_time_ns
        got.setdefault(stream, []).append(values)
    np.testing.assert_array_equal(np.array(got["gyro"]), ref.streams["gyro"].values)
    np.testing.assert_array_equal(np.array(got["wheels"]), ref.streams["wheels"].values)
    assert bag_topics(sim_bag)["/gyro"] == ("sensor_msgs/msg/Imu", 50)
    times = [m.log_time_ns for m in read_bag(sim_bag, deserialize=False)]
    assert times == sorted(times)


def test_schema_is_complete_rosbag2_style():
    text = ros2msg_schema("sensor_msgs/msg/Imu")
    assert text.startswith("# This is a message to hold data from an IMU")
    sep = "=" * 80
    for dep in ("std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Quaternion",
                "geometry_msgs/Vector3"):
        assert f"{sep}\nMSG: {dep}\n" in text
    assert text.count("MSG: geometry_msgs/Vector3\n") == 1


def test_our_reader_reads_a_bag_written_by_rosbags(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    Vector3Stamped = ts.types["geometry_msgs/msg/Vector3Stamped"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    Vector3 = ts.types["geometry_msgs/msg/Vector3"]
    bag = tmp_path / "rb"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/uv_sensor", "geometry_msgs/msg/Vector3Stamped", typestore=ts)
        for k in range(5):
            msg = Vector3Stamped(Header(Time(k, 5), "uv_sensor"), Vector3(0.1 * k, -0.2, 0.0))
            w.write(conn, k * 1_000_000_000 + 5, ts.serialize_cdr(msg, conn.msgtype))
    msgs = list(read_bag(bag))
    assert [m.topic for m in msgs] == ["/uv_sensor"] * 5
    stamp, values = msg_to_sample("uv_sensor", msgs[3].message)
    assert stamp == pytest.approx(3.000000005) and values == pytest.approx((0.3, -0.2))
    assert bag_topics(bag) == {"/uv_sensor": ("geometry_msgs/msg/Vector3Stamped", 5)}


def test_writer_rotates_files_and_close_is_idempotent(tmp_path):
    path = tmp_path / "log.mcap"
    bag = BagWriter(path, max_bytes=20_000, compression="lz4")
    for k in range(3000):
        bag.write("/torque_cmd", sample_to_msg("torque_cmd", k * 0.1, (k, 0.0, -1.0)),
                  k * 100_000_000)
    bag.close()
    bag.close()
    assert len(bag.paths) > 2
    assert [p.name for p in bag.paths[:2]] == ["log_0.mcap", "log_1.mcap"]
    for p in bag.paths[:-1]:
        assert p.stat().st_size < 40_000
    xs = [msg_to_sample("torque_cmd", m.message)[1][0] for m in read_bag(bag.paths)]
    assert xs == [float(k) for k in range(3000)]
    with pytest.raises(BagError, match="write to a closed bag"):
        bag.write("/torque_cmd", sample_to_msg("torque_cmd", 0.0, (0, 0, 0)), 0)


@pytest.mark.slow
def test_writer_bag_directory_is_a_rosbag2_bag(tmp_path):
    """directory=True: DIR/DIR_<i>.mcap + metadata.yaml (format 9) listing every kept part;
    rosbags' rosbag2 Reader reads every message; each part has the ``rosbag2`` metadata record;
    max_files drops the oldest parts from disk and from metadata.yaml."""
    import yaml
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader

    from spacecraft_fdi.bag.writer import sensor_qos_yaml

    bag_dir = tmp_path / "run"
    bag = BagWriter(bag_dir, directory=True, max_bytes=20_000, compression="lz4", max_files=4,
                    distro="jazzy")
    bag.add_topic("/fdi/thresholds", "std_msgs/msg/Float64MultiArray",
                  qos=sensor_qos_yaml(reliable=True, depth=1, transient_local=True))
    from std_msgs.msg import Float64MultiArray

    bag.write("/fdi/thresholds", Float64MultiArray(data=[1.0]), 1)
    for k in range(3000):
        bag.write("/torque_cmd", sample_to_msg("torque_cmd", k * 0.1, (k, 0.0, -1.0)),
                  k * 100_000_000 + 2)
    bag.close()
    assert len(bag.paths) > 4 and bag.paths[0].name == "run_0.mcap"
    kept = sorted(p.name for p in bag_dir.glob("*.mcap"))
    assert kept == sorted(p.name for p in bag.paths[-4:])        # oldest parts deleted
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["ros_distro"] == "jazzy"
    assert meta["relative_file_paths"] == [p.name for p in bag.paths[-4:]]
    assert [f["path"] for f in meta["files"]] == meta["relative_file_paths"]
    with Reader(bag_dir) as reader:
        xs = [msg_to_sample("torque_cmd", ts_deserialize(raw, c.msgtype))[1][0]
              for c, _t, raw in reader.messages() if c.topic == "/torque_cmd"]
        assert reader.message_count == meta["message_count"] == len(xs)
    assert xs == [float(k) for k in range(3000 - len(xs), 3000)]   # the newest, in order
    with open(bag_dir / meta["relative_file_paths"][-1], "rb") as f:
        reader = make_reader(f)
        records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        channels = {c.topic: c for c in reader.get_summary().channels.values()}
    assert records[-1].metadata["ROS_DISTRO"] == "jazzy"
    own = yaml.safe_load(records[-1].metadata["serialized_metadata"])
    assert own["relative_file_paths"] == [meta["relative_file_paths"][-1]]
    # every part declares every topic (as rosbag2's split), with its offered QoS
    assert "durability: transient_local" in channels["/fdi/thresholds"].metadata[
        "offered_qos_profiles"]
    assert set(channels["/torque_cmd"].metadata) == {"offered_qos_profiles", "topic_type_hash"}
    with pytest.raises(BagError, match="exists and is not a directory"):
        BagWriter(next(bag_dir.glob("*.mcap")), directory=True)
    with pytest.raises(BagError, match="max_files must be >= 0"):
        BagWriter(tmp_path / "x", directory=True, max_files=-1)


def ts_deserialize(raw: bytes, msgtype: str):
    """rclpy's deserialisation of a raw CDR message of ``msgtype``."""
    from rclpy.serialization import deserialize_message

    from spacecraft_fdi.bag import message_class

    return deserialize_message(raw, message_class(msgtype))


def test_close_requested_during_a_write_finishes_the_file(tmp_path):
    bag = BagWriter(tmp_path / "s.mcap")
    bag._busy = True          # what a signal handler interrupting write() sees
    bag.close()
    assert not bag.closed
    bag._busy = False
    bag.write("/uv_sensor", sample_to_msg("uv_sensor", 0.0, (0.0, 0.0)), 0)
    assert bag.closed
    expected = {"/uv_sensor": ("geometry_msgs/msg/Vector3Stamped", 1)}
    assert bag_topics(tmp_path / "s.mcap") == expected


def test_truncated_bag_is_readable_up_to_the_last_chunk(tmp_path):
    path = tmp_path / "k.mcap"
    bag = BagWriter(path, chunk_size=2000)
    for k in range(500):
        bag.write("/uv_sensor", sample_to_msg("uv_sensor", k * 0.1, (k, 0.0)), k * 100_000_000)
    bag._file.flush()                 # as after SIGKILL: chunks on disk, no summary
    data = path.read_bytes()
    bag.flush()                       # the chunk in progress too
    flushed = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data)
    bag.close()
    msgs = list(read_bag(cut))
    assert 100 < len(msgs) < 500
    assert [msg_to_sample("uv_sensor", m.message)[1][0] for m in msgs] == list(range(len(msgs)))
    cut.write_bytes(flushed)
    assert len(list(read_bag(cut))) == 500


def test_reader_errors(tmp_path):
    with pytest.raises(BagError, match="no such bag file"):
        list(read_bag(tmp_path / "none.mcap"))
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap at all")
    with pytest.raises(BagError, match=r"junk\.mcap: not an MCAP file"):
        list(read_bag(junk))
    with pytest.raises(BagError, match="compression must be one of"):
        BagWriter(tmp_path / "x.mcap", compression="gzip")


def test_conversions_round_trip_and_are_strict():
    for stream, values in (("gyro", (1e-6, -2e-6, 3e-6)), ("uv_sensor", (0.01, -0.02)),
                           ("wheels", (30.0, -20.0, 25.0)), ("torque_cmd", (0.1, -0.2, 0.0))):
        msg = sample_to_msg(stream, 12.3456789, values)
        assert msg_to_sample(stream, msg) == (pytest.approx(12.3456789), values)
    nan = msg_to_sample("gyro", sample_to_msg("gyro", 0.0, (math.nan, 0.0, 0.0)))[1]
    assert math.isnan(nan[0])
    from sensor_msgs.msg import JointState

    js = JointState(name=["wheel1", "wheel3"], velocity=[1.0, 2.0])
    with pytest.raises(MessageError, match=r"topic '/wheels': field 'name' lacks joint 'wheel2'"):
        msg_to_sample("wheels", js)
    js = JointState(name=["wheel3", "wheel1", "wheel2"], velocity=[3.0, 1.0])
    with pytest.raises(MessageError, match=r"topic '/w': field 'velocity' has 2 entries for 3"):
        msg_to_sample("wheels", js, topic="/w")
    js = JointState(name=["wheel3", "wheel1", "wheel2"], velocity=[3.0, 1.0, 2.0])
    assert msg_to_sample("wheels", js)[1] == (1.0, 2.0, 3.0)
    with pytest.raises(MessageError, match=r"topic '/gyro': expected a sensor_msgs/msg/Imu"):
        msg_to_sample("gyro", js)
    with pytest.raises(MessageError, match=r"stream 'gyro': 2 values, expected 3"):
        sample_to_msg("gyro", 0.0, (1.0, 2.0))
    vals = (1.0, 0, 0, 0, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0, 0, 0)
    assert msg_to_truth("truth_faults", truth_to_msg("truth_faults", 2.0, vals)) == (2.0, vals)


def test_serialize_trims_to_what_rosbags_accepts():
    from rclpy.serialization import deserialize_message
    from rosbags.typesys import Stores, get_typestore
    from sensor_msgs.msg import JointState

    from spacecraft_fdi.bag import serialize

    msg = sample_to_msg("wheels", 1.0, (1.0, 2.0, 3.0))
    msgtype, data = serialize(msg)
    assert msgtype == "sensor_msgs/msg/JointState"
    ts = get_typestore(Stores.ROS2_JAZZY)
    assert list(ts.deserialize_cdr(data, msgtype).velocity) == [1.0, 2.0, 3.0]
    assert list(deserialize_message(data, JointState).name) == ["wheel1", "wheel2", "wheel3"]
