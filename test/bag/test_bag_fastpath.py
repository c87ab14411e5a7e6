# SPDX-License-Identifier: Apache-2.0
"""Fast CDR encoders/decoders and the fast MCAP chunk reader against the generic paths.

* encoders (:mod:`spacecraft_fdi.bag.cdr`, ``simbag.fast_encoders``) give the bytes of the
  trimmed rclpy serialisation, except alignment padding, which rclpy leaves uninitialised
  (garbage) and we write as zeros: compared with padding masked, and round-tripped through
  ``deserialize_message``;
* ``read_bag_samples`` (fast decoders) gives exactly what ``deserialize_message`` +
  ``msg_to_sample`` gives (``fast=False``) on our bags, on a bag written by ``rosbags`` and on
  buffers the fast path must refuse;
* the chunk reader yields what the mcap library yields, in the same order.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

import pytest

from spacecraft_fdi.bag import BagWriter, cdr, read_bag, read_bag_raw, serialize
from spacecraft_fdi.bag.samples import read_bag_samples
from spacecraft_fdi.errors import MessageError
from spacecraft_fdi.ros.convert import (
    cdr_sample_decoder,
    msg_to_sample_ns,
    ros2msg_schema_of,
    sample_to_msg,
    truth_to_msg,
)
from spacecraft_fdi.ros.simbag import fast_encoders, write_sim_bag
from spacecraft_fdi.sim import Simulator, load_scenario, load_sim_config
from spacecraft_fdi.sim.names import message_extras

NAN, INF = float("nan"), float("inf")
VALUE_SETS = [
    (0.1, -2.5e-7, 3.0, 4.0, 5.0, 6.0),
    (NAN, INF, -INF, NAN, 1e308, -0.0),
    (-0.0, 0.0, 5e-324, -1.0, 2.0 ** 60, 1e-300),
]
STAMPS_NS = [0, 1, 999_999_999, 1_000_000_000, 123_456_789_012, 2_147_483_647_999_999_999]


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def _same(a: tuple, b: tuple) -> bool:
    """Equal sample lists/tuples, NaN == NaN, -0.0 != 0.0 (bit-exact floats)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return _bits(a) == _bits(b)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def _padding_mask(fmt: str) -> list[bool]:
    """True at each byte a struct format fills with pad bytes ``x``."""
    mask: list[bool] = []
    size = {"x": 1, "i": 4, "I": 4, "d": 8, "s": 1}
    for count, code in re.findall(r"(\d*)([a-zA-Z])", fmt):
        n = int(count) if count else 1
        if code == "s":
            mask.extend([False] * n)
        else:
            mask.extend([code == "x"] * (n * size[code]))
    return mask


def _equal_but_padding(ours: bytes, ref: bytes, fmt: str) -> bool:
    mask = _padding_mask(fmt)
    assert len(mask) == len(ours)
    if len(ours) != len(ref):
        return False
    pads = [ours[i] for i, m in enumerate(mask) if m]
    assert all(b == 0 for b in pads)
    return all(m or a == b for a, b, m in zip(ours, ref, mask, strict=True))


def _rclpy_msg(stream: str, ns: int, values: tuple[float, ...]):
    if stream.startswith("truth_"):
        return truth_to_msg(stream, ns * 1e-9, values, stamp_ns=ns)
    return sample_to_msg(stream, ns * 1e-9, values, stamp_ns=ns)


def _fmt_of(stream: str, msg) -> str:
    frame = msg.header.frame_id
    if stream == "gyro":
        return cdr._imu_struct(frame)[0].format
    if stream in ("wheels", "truth_wheels"):
        return cdr._joint_state_struct(frame, tuple(msg.name), len(msg.position),
                                       len(msg.velocity), len(msg.effort))[0].format
    return cdr._vector3_stamped_struct(frame)[0].format


NVALUES = {"gyro": 3, "uv_sensor": 2, "wheels": 3, "torque_cmd": 3,
           "truth_angular_velocity": 3, "truth_attitude": 3, "truth_wheels": 6}


@pytest.mark.parametrize("stream", sorted(NVALUES))
def test_sim_encoders_match_rclpy_serialisation(stream):
    from rclpy.serialization import deserialize_message

    enc = fast_encoders()[stream]
    for ns in STAMPS_NS:
        for vals in VALUE_SETS:
            values = vals[:NVALUES[stream]]
            msg = _rclpy_msg(stream, ns, values)
            _msgtype, ref = serialize(msg)
            ours = enc(ns, values)
            assert _equal_but_padding(ours, ref, _fmt_of(stream, msg)), (stream, ns, values)
            back = deserialize_message(ours, type(msg))
            assert _same(_fields(back), _fields(msg))


def _fields(msg) -> tuple:
    """A message as nested tuples of floats/ints/strings (for bit-exact comparison)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return tuple(_fields(getattr(msg, f)) for f in msg.get_fields_and_field_types())
    if isinstance(msg, (list, tuple)) or type(msg).__name__ in ("array", "ndarray"):
        return tuple(_fields(v) for v in msg)
    if isinstance(msg, float) or type(msg).__name__ == "float64":
        return float(msg)
    return msg


@pytest.mark.parametrize("frame", ["", "body", "a", "abc", "ünïcødé_frame", "x" * 13])
def test_generic_encoders_match_rclpy_for_any_frame_and_joint_lists(frame):
    from geometry_msgs.msg import Vector3Stamped
    from sensor_msgs.msg import Imu, JointState

    v = Vector3Stamped()
    v.header.stamp.sec, v.header.stamp.nanosec, v.header.frame_id = -3, 7, frame
    v.vector.x, v.vector.y, v.vector.z = NAN, -0.0, 1e-310
    ours = cdr.encode_vector3_stamped(-3, 7, frame, NAN, -0.0, 1e-310)
    assert _equal_but_padding(ours, serialize(v)[1], _fmt_of("uv_sensor", v))

    m = Imu()
    m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = 5, 6, frame
    m.orientation.x, m.orientation.w = 0.5, NAN
    cov = [float(i) - 4.0 for i in range(9)]
    m.orientation_covariance = cov
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = 1.0, INF, -2.0
    m.angular_velocity_covariance = cov[::-1]
    m.linear_acceleration.z = 9.81
    m.linear_acceleration_covariance = [NAN] * 9
    ours = cdr.encode_imu(5, 6, frame, (0.5, 0.0, 0.0, NAN), cov, (1.0, INF, -2.0), cov[::-1],
                          (0.0, 0.0, 9.81), [NAN] * 9)
    assert _equal_but_padding(ours, serialize(m)[1], _fmt_of("gyro", m))

    for names, pos, vel, eff in [((), (), (), ()),
                                 (("wheel1", "wheel2", "wheel3"), (), (1.0, 2.0, 3.0), ()),
                                 (("j",), (NAN,), (), (4.0,)),
                                 (("a", "bb", "ccc", "dddd", ""), (1.0,) * 5, (2.0,) * 5, ()),
                                 ((frame, "x"), (), (), (-0.0, 1.0))]:
        j = JointState()
        j.header.stamp.sec, j.header.stamp.nanosec, j.header.frame_id = 1, 2, frame
        j.name, j.position, j.velocity, j.effort = list(names), list(pos), list(vel), list(eff)
        ours = cdr.encode_joint_state(1, 2, frame, names, pos, vel, eff)
        assert _equal_but_padding(ours, serialize(j)[1], _fmt_of("wheels", j)), names
        got = cdr.decode_joint_state(ours)
        assert got is not None and _same(got[2:], (tuple(names), pos, vel, eff))


def test_fast_and_rclpy_sim_bags_hold_the_same_messages(tmp_path):
    from rclpy.serialization import deserialize_message

    from spacecraft_fdi.bag.schema import message_class

    sim = lambda: Simulator(load_sim_config(), load_scenario("case3"), duration=4.0)  # noqa: E731
    fast, slow = tmp_path / "fast.mcap", tmp_path / "slow.mcap"
    assert write_sim_bag(fast, sim()) == write_sim_bag(slow, sim(), fast=False)
    a, b = list(read_bag(fast, deserialize=False)), list(read_bag(slow, deserialize=False))
    assert [(m.topic, m.msgtype, m.log_time_ns) for m in a] == \
        [(m.topic, m.msgtype, m.log_time_ns) for m in b]
    for x, y in zip(a, b, strict=True):
        cls = message_class(x.msgtype)
        assert len(x.message) == len(y.message)
        assert _same(_fields(deserialize_message(x.message, cls)),
                     _fields(deserialize_message(y.message, cls)))


def test_rosbags_reads_fast_encoded_bag(tmp_path):
    from rosbags.highlevel import AnyReader

    path = tmp_path / "b.mcap"
    write_sim_bag(path, Simulator(load_sim_config(), load_scenario("case3"), duration=2.0))
    with AnyReader([path]) as reader:
        n = 0
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            n += 1
            if conn.topic == "/wheels":
                assert list(msg.name) == ["wheel1", "wheel2", "wheel3"]
    assert n == sum(1 for _ in read_bag(path, deserialize=False))


def _write_sensor_bag(path: Path, rows) -> None:
    with BagWriter(path) as bag:
        for topic, msg, ns in rows:
            bag.write(topic, msg, ns)


def _odd_samples():
    from sensor_msgs.msg import JointState

    rows = []
    for k in range(30):
        ns = 1_000_000_000 + k * 100_000_000
        vals = (NAN if k == 3 else 0.01 * k, INF if k == 4 else -0.02, -0.0)
        rows.append(("/gyro", sample_to_msg("gyro", 0.0, vals, stamp_ns=ns,
                                            frame_id="" if k % 2 else None,
                                            extra=message_extras(1e-5)["gyro"]
                                            if k % 3 else None), ns))
        rows.append(("/uv_sensor", sample_to_msg("uv_sensor", 0.0, vals[:2], stamp_ns=ns), ns))
        rows.append(("/torque_cmd", sample_to_msg("torque_cmd", 0.0, vals, stamp_ns=ns), ns))
        j = JointState()
        j.header.stamp.sec, j.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        if k % 3 == 0:     # the documented order
            j.name, j.velocity = ["wheel1", "wheel2", "wheel3"], [1.0 * k, NAN, 3.0]
        elif k % 3 == 1:   # other order, extra joint, positions: generic path reorders
            j.name = ["wheel3", "extra", "wheel1", "wheel2"]
            j.position, j.velocity = [0.0] * 4, [3.0, 9.0, 1.0 * k, 2.0]
        else:              # efforts too
            j.name, j.velocity, j.effort = ["wheel1", "wheel2", "wheel3"], [k, 2.0, 3.0], [0.1] * 3
        rows.append(("/wheels", j, ns))
    return rows


def test_fast_read_equals_generic_read_on_our_bags(tmp_path):
    sim_path = tmp_path / "sim.mcap"
    write_sim_bag(sim_path, Simulator(load_sim_config(), load_scenario("case3"), duration=6.0))
    odd = tmp_path / "odd.mcap"
    _write_sensor_bag(odd, _odd_samples())
    for path in (sim_path, odd):
        fast, slow = read_bag_samples(path), read_bag_samples(path, fast=False)
        assert _same(fast.samples, slow.samples)
        assert fast.counts == slow.counts and fast.fault_onset_s == slow.fault_onset_s
    assert sum(read_bag_samples(odd).counts.values()) == 120


def test_fast_decoders_are_used_on_our_bags_and_agree_per_message(tmp_path):
    from rclpy.serialization import deserialize_message

    from spacecraft_fdi.bag.schema import message_class

    odd = tmp_path / "odd.mcap"
    _write_sensor_bag(odd, _odd_samples())
    stream_of = {"/gyro": "gyro", "/uv_sensor": "uv_sensor", "/wheels": "wheels",
                 "/torque_cmd": "torque_cmd"}
    used = refused = 0
    for m in read_bag_raw(odd):
        stream = stream_of[m.topic]
        dec = cdr_sample_decoder(stream, m.msgtype, m.schema)
        assert dec is not None
        got = dec(m.data)
        ref = msg_to_sample_ns(stream, deserialize_message(m.data, message_class(m.msgtype)))
        if got is None:
            refused += 1
        else:
            used += 1
            assert _same(got, ref)
    assert used == 110 and refused == 10   # the 10 reordered JointStates take the generic path


def test_fast_decoders_refuse_what_they_do_not_fully_recognise():
    schema = ros2msg_schema_of("uv_sensor")
    dec = cdr_sample_decoder("uv_sensor", "geometry_msgs/msg/Vector3Stamped", schema)
    good = serialize(sample_to_msg("uv_sensor", 1.0, (0.5, 0.25)))[1]
    assert dec(good) == (1_000_000_000, (0.5, 0.25))
    assert dec(good + b"\x00" * 8) is None                    # longer than encoded
    assert dec(good[:-1]) is None                             # truncated
    assert dec(b"\x00\x00\x00\x00" + good[4:]) is None        # big-endian encapsulation
    bad_utf8 = bytearray(good)
    bad_utf8[16] = 0xFF
    assert dec(bytes(bad_utf8)) is None
    # wrong type for the stream, unknown schema text, other msg definition: no fast decoder
    assert cdr_sample_decoder("gyro", "geometry_msgs/msg/Vector3Stamped", schema) is None
    assert cdr_sample_decoder("uv_sensor", "geometry_msgs/msg/Vector3Stamped", None) is None
    other = schema.replace("float64 x", "float32 x")
    # another definition in the bag: no fixed decoder, the generic one reads the bag's layout
    # (test_bag_generic_cdr.py), so the installed layout's bytes read as other values
    generic = cdr_sample_decoder("uv_sensor", "geometry_msgs/msg/Vector3Stamped", other)
    assert generic is not None and generic is not dec
    assert generic(good) not in (None, (1_000_000_000, (0.5, 0.25)))
    ros1_style = schema.replace("builtin_interfaces/Time stamp", "time stamp")
    assert cdr_sample_decoder("uv_sensor", "geometry_msgs/msg/Vector3Stamped",
                              ros1_style) is None
    # comments and blank lines do not matter
    stripped = "\n".join(line.split("#")[0] for line in schema.splitlines())
    assert cdr_sample_decoder("uv_sensor", "geometry_msgs/msg/Vector3Stamped",
                              stripped.encode()) is not None
    assert not cdr.layout_matches("diagnostic_msgs/msg/DiagnosticArray")


def test_longer_buffers_are_refused_by_both_paths(tmp_path):
    """Bytes after a whole message (issue 23, finding 4: were decoded by the generic path,
    the tail ignored) are refused by the fast and the generic path alike; the tail that
    rclpy's own serialisation leaves after a JointState (rmw_fastrtps's size estimate) is
    not "after the message" and reads the same both ways."""
    from rclpy.serialization import serialize_message

    path = tmp_path / "tail.mcap"
    with BagWriter(path) as bag:
        for k in range(5):
            ns = k * 100_000_000
            msgtype, data = serialize(sample_to_msg("gyro", 0.0, (k, 2.0, 3.0), stamp_ns=ns))
            bag.write_serialized("/gyro", msgtype, data + b"\x00" * 8, ns)
    for fast in (True, False):
        with pytest.raises(MessageError, match=r"tail\.mcap: topic '/gyro': 8 bytes after "
                           r"the end of the sensor_msgs/msg/Imu \(\d+ bytes, the message ends "
                           r"at byte \d+\): not that type, or damaged"):
            read_bag_samples(path, fast=fast)
    path = tmp_path / "rclpy_tail.mcap"
    with BagWriter(path) as bag:
        for k in range(5):
            ns = k * 100_000_000
            msg = sample_to_msg("wheels", 0.0, (k, 2.0, 3.0), stamp_ns=ns)
            raw = serialize_message(msg)           # untrimmed: the estimate's tail
            assert len(raw) > len(serialize(msg)[1])
            bag.write_serialized("/wheels", "sensor_msgs/msg/JointState", raw, ns)
    fast, slow = read_bag_samples(path), read_bag_samples(path, fast=False)
    assert _same(fast.samples, slow.samples) and len(fast.samples) == 5


def test_fast_read_equals_generic_read_on_a_rosbags_bag(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    t = ts.types
    Header, Time = t["std_msgs/msg/Header"], t["builtin_interfaces/msg/Time"]
    Vector3, Quaternion = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Quaternion"]
    import numpy as np

    bag = tmp_path / "rb"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {topic: w.add_connection(topic, msgtype, typestore=ts) for topic, msgtype in (
            ("/gyro", "sensor_msgs/msg/Imu"), ("/uv_sensor", "geometry_msgs/msg/Vector3Stamped"),
            ("/wheels", "sensor_msgs/msg/JointState"),
            ("/torque_cmd", "geometry_msgs/msg/Vector3Stamped"))}
        for k in range(20):
            ns = 10 * 1_000_000_000 + k * 100_000_000
            hdr = Header(Time(*divmod(ns, 1_000_000_000)), "body")
            cov = np.zeros(9)
            msgs = {
                "/gyro": t["sensor_msgs/msg/Imu"](
                    hdr, Quaternion(0.0, 0.0, 0.0, 1.0), cov,
                    Vector3(0.001 * k, NAN if k == 5 else -0.002, 0.003), cov,
                    Vector3(0.0, 0.0, 0.0), cov),
                "/uv_sensor": t["geometry_msgs/msg/Vector3Stamped"](
                    hdr, Vector3(0.01 * k, -0.0, 0.0)),
                "/torque_cmd": t["geometry_msgs/msg/Vector3Stamped"](
                    hdr, Vector3(1e-3, 2e-3, INF if k == 7 else 3e-3)),
                "/wheels": t["sensor_msgs/msg/JointState"](
                    hdr, ["wheel1", "wheel2", "wheel3"] if k % 2 else
                    ["wheel2", "wheel3", "wheel1"],
                    np.array([], dtype=np.float64), np.array([1.0 * k, 2.0, 3.0]),
                    np.array([], dtype=np.float64)),
            }
            for topic, msg in msgs.items():
                w.write(conns[topic], ns, ts.serialize_cdr(msg, conns[topic].msgtype))
    fast, slow = read_bag_samples(bag), read_bag_samples(bag, fast=False)
    assert len(fast.samples) == 80
    # rosbags spells the definitions differently (qualified names): still the fast path
    stream_of = {"/gyro": "gyro", "/uv_sensor": "uv_sensor", "/wheels": "wheels",
                 "/torque_cmd": "torque_cmd"}
    first = {m.topic: m for m in read_bag_raw(bag)}
    assert all(cdr_sample_decoder(stream_of[t], m.msgtype, m.schema) is not None
               for t, m in first.items())
    assert _same(fast.samples, slow.samples)
    wheels = [s for s in fast.samples if s[0] == "wheels"]
    assert wheels[0][2] == (3.0, 0.0, 2.0) and wheels[1][2] == (1.0, 2.0, 3.0)  # reordered


def test_bad_joint_names_raise_through_the_generic_path(tmp_path):
    from sensor_msgs.msg import JointState

    j = JointState()
    j.name, j.velocity = ["wheel1", "wheel3", "wheelX"], [1.0, 2.0, 3.0]
    path = tmp_path / "bad.mcap"
    _write_sensor_bag(path, [("/wheels", j, 0)])
    with pytest.raises(MessageError, match=r"topic '/wheels': field 'name' lacks joint 'wheel2'"):
        read_bag_samples(path)


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_chunk_reader_matches_the_mcap_library(tmp_path, compression):
    from mcap.reader import make_reader

    path = tmp_path / f"{compression}.mcap"
    rows = _odd_samples()
    # out-of-order log times and ties across topics, several chunks
    rows = [(topic, msg, ns if i % 7 else ns - 250_000_000) for i, (topic, msg, ns)
            in enumerate(rows)]
    with BagWriter(path, compression=compression, chunk_size=2000) as bag:
        for topic, msg, ns in rows:
            bag.write(topic, msg, ns)
    for topics in (None, ["/wheels", "/gyro"], ["/nothing"]):
        with open(path, "rb") as f:
            ref = [(m.log_time, c.topic, s.name, m.data, s.data) for s, c, m in
                   make_reader(f).iter_messages(topics=topics, log_time_order=True)]
        got = [tuple(m) for m in read_bag_raw(path, topics=topics)]
        assert got == ref
        assert len(got) == {None: 120, "/nothing": 0}.get(topics and topics[0], 60)


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_lean_writer_writes_the_same_file_as_the_mcap_library(tmp_path, monkeypatch,
                                                              compression):
    import spacecraft_fdi.bag.writer as writer_module

    # serialised once: rclpy's padding bytes are uninitialised memory (differ call to call)
    rows = [(topic, *serialize(msg), ns if i % 5 else ns - 300_000_000)
            for i, (topic, msg, ns) in enumerate(_odd_samples())]

    def write(path: Path) -> bytes:
        with BagWriter(path, compression=compression, chunk_size=1500) as bag:
            for topic, msgtype, data, ns in rows:
                bag.write_serialized(topic, msgtype, data, ns)
            bag.flush()
            for topic, msgtype, data, ns in rows[:7]:
                bag.write_serialized(topic, msgtype, data, ns + 10)
        return path.read_bytes()

    # same file name: the rosbag2 metadata record names the file
    (tmp_path / "lean").mkdir()
    (tmp_path / "plain").mkdir()
    lean = write(tmp_path / "lean" / "log.mcap")
    monkeypatch.setattr(writer_module, "_LEAN", False)
    plain = write(tmp_path / "plain" / "log.mcap")
    assert lean == plain
    with open(tmp_path / "x.mcap", "wb") as f:
        assert type(writer_module._make_writer(f)).__name__ == "_LeanWriter"


def test_chunk_reader_reports_a_non_cdr_channel(tmp_path):
    from mcap.writer import Writer

    from spacecraft_fdi.errors import BagError

    path = tmp_path / "json.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="test")
        sid = w.register_schema(name="x", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/gyro", message_encoding="json", schema_id=sid)
        w.add_message(cid, log_time=1, data=b"{}", publish_time=1)
        w.finish()
    with pytest.raises(BagError, match=r"topic '/gyro' has message encoding 'json', not cdr"):
        list(read_bag_raw(path))
    with pytest.raises(BagError, match=r"topic '/gyro' has message encoding 'json'"):
        read_bag_samples(path)


def test_joint_names_memo_is_exact_across_frames_and_lists():
    """The Python decode_joint_state reuses the last names section when its bytes repeat
    (bag/cdr.py): the result equals a decode without the memo for any sequence of frames
    (which shift the section's offset), name lists and truncations. (The C twin has no memo;
    test_bag_cdr_native.py compares the two.)"""
    cases = [("f", ("wheel1", "wheel2", "wheel3")), ("frame_long", ("wheel1", "wheel2", "wheel3")),
             ("", ("wheel1", "wheel2", "wheel3")), ("f", ("wheel1", "wheel2")),
             ("f", ("wheel1", "wheel2", "wheel3", "x")), ("abc", ("wheel1", "wheel2", "wheel3"))]
    for frame, names in cases * 2:
        data = cdr.encode_joint_state(1, 2, frame, names, (), tuple(range(len(names))), ())
        for buf in (data, data[:-1], data[:-8], data + b"\x00" * 8):
            warm = cdr.decode_joint_state_python(buf)
            cdr._JOINT_NAMES = None
            cold = cdr.decode_joint_state_python(buf)
            assert warm == cold, (frame, names, len(buf))
            if buf is data:
                assert cold is not None and cold[2] == names and cold[4] == tuple(
                    float(i) for i in range(len(names)))
