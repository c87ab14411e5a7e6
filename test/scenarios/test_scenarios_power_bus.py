# SPDX-License-Identifier: Apache-2.0
"""A power subsystem on sensor_msgs/msg/BatteryState, end to end (test/data/power/).

Interface load (float32 fields, a float32[] sequence by index, constants on uint8 and bool
fields), the model-driven simulator's bag (written by the generic schema-driven encoder), and
the replay's reading of it (the generic decoder, driven by the bag's own schema) against the
rclpy path; a bag whose BatteryState schema is another definition than the installed one is
read by its own schema.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from spacecraft_fdi.bag import read_bag, read_bag_raw
from spacecraft_fdi.bag.convert import StreamCodec
from spacecraft_fdi.bag.generic_cdr import encode_message
from spacecraft_fdi.bag.modelbag import write_model_bag
from spacecraft_fdi.bag.samples import read_bag_samples
from spacecraft_fdi.bag.schema import ros2msg_schema
from spacecraft_fdi.bag.writer import serialize
from spacecraft_fdi.errors import InterfaceError
from spacecraft_fdi.interface import load_interface
from spacecraft_fdi.interface.msgdef import parse_schema
from spacecraft_fdi.model import load_model
from spacecraft_fdi.modelsim import run_model_scenario

DATA = Path(__file__).parent.parent / "data" / "power"
MODEL = DATA / "models" / "power.yaml"
IFACE = DATA / "interfaces" / "power.yaml"
SCENARIO = DATA / "scenarios" / "power.yaml"
BS = "sensor_msgs/msg/BatteryState"


def _f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    iface = load_interface(IFACE, model=load_model(MODEL))
    result = run_model_scenario(MODEL, SCENARIO)
    out = tmp_path_factory.mktemp("power") / "power.mcap"
    write_model_bag(result, iface, out)
    return iface, result, out


def test_the_interface_names_battery_state_fields(sim):
    iface, _result, _out = sim
    battery = iface.stream("battery")
    assert battery.msgtype == BS
    assert [c.path.text for c in battery.channels][-3:] == ["cell_voltage[0]",
                                                             "cell_voltage[1]",
                                                             "cell_voltage[2]"]
    assert iface.stream("load").stamp.value == "receipt"


@pytest.mark.parametrize(("path", "match"), [
    ("location", r"field 'location' is a string, not a number"),
    ("cell_voltage", r"field 'cell_voltage' is an array \(float32\[\]\)"),
    ("voltage[0]", r"'voltage' is a float32, not an array"),
    ("cell_voltage[cell1]", r"a \[KEY\] selects by the message's 'name' sequence"),
    ("volts", r"sensor_msgs/msg/BatteryState has no field 'volts'"),
])
def test_bad_battery_paths_are_one_line_errors(tmp_path, path, match):
    text = IFACE.read_text().replace("path: voltage,", f"path: \"{path}\",")
    f = tmp_path / "power.yaml"
    f.write_text(text)
    with pytest.raises(InterfaceError, match=match):
        load_interface(f)


def test_simulated_bag_holds_battery_state_as_rclpy_reads_it(sim):
    _iface, result, out = sim
    msgs = [m for m in read_bag(out, topics=["/eps/battery"])]
    # the battery stream at its interface rate_hz (1 Hz) on the scenario's 2 Hz grid
    assert 2 * len(msgs) == len(result.stamps_ns) == 60
    k = 44
    m = msgs[k // 2].message
    assert msgs[k // 2].log_time_ns == result.stamps_ns[k]
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == divmod(int(result.stamps_ns[k]),
                                                                  1_000_000_000)
    assert m.header.frame_id == "battery"
    assert m.voltage == _f32(result.signals["y_V"][k])
    assert m.temperature == _f32(result.signals["y_T"][k])
    assert list(m.cell_voltage) == [_f32(result.signals[f"y_c{i}"][k]) for i in (1, 2, 3)]
    assert m.design_capacity == 20.0 and m.power_supply_technology == 2 and m.present is True
    assert m.location == "" and list(m.cell_temperature) == []
    # the fault on cell 2 from t = 20 s
    assert m.cell_voltage[1] < m.cell_voltage[0] - 0.1
    loads = [x.message.data for x in read_bag(out, topics=["/eps/load_current"])]
    assert loads[k] == _f32(result.signals["i_load"][k]) == 9.5


def test_generic_encoder_gives_the_bytes_rclpy_serialises(sim):
    iface, result, _out = sim
    for stream in iface.streams:
        codec = StreamCodec(stream)
        enc = codec.cdr_encoder()
        assert enc is not None, stream.name
        for k in (0, 17, 59):
            ns = int(result.stamps_ns[k])
            row = [float(result.signals[s][k]) for s in stream.signals]
            want = serialize(codec.encode(ns, row))[1]
            got = enc(ns, row)
            assert len(got) == len(want)
            # rclpy leaves alignment padding uninitialised: compare what it deserialises to
            from rclpy.serialization import deserialize_message

            assert deserialize_message(got, codec.cls) == deserialize_message(want, codec.cls)


def test_replay_reads_the_bag_with_the_generic_decoder_as_rclpy_does(sim):
    iface, result, out = sim
    raw = next(r for r in read_bag_raw(out, topics=["/eps/battery"]))
    dec = StreamCodec(iface.stream("battery")).cdr_decoder(BS, raw[4])
    assert dec is not None and dec.__qualname__.startswith("stream_decoder")
    fast = read_bag_samples(out, interface=iface)
    slow = read_bag_samples(out, interface=iface, fast=False)
    assert fast.samples == slow.samples
    battery = [v for s, _t, v in fast.samples if s == "battery"]
    np.testing.assert_array_equal([v[0] for v in battery],
                                  [_f32(x) for x in result.signals["y_V"][::2]])
    np.testing.assert_array_equal([v[6] for v in battery],
                                  [_f32(x) for x in result.signals["y_c2"][::2]])


def test_a_bag_with_its_own_battery_state_definition_is_read_by_that_definition(tmp_path):
    """A vendor's BatteryState with an extra field after ``voltage``: rclpy (the installed
    class) would read shifted bytes; the generic decoder reads the bag's schema."""
    from mcap.writer import Writer

    iface = load_interface(IFACE)
    schema = ros2msg_schema(BS).replace("float32 voltage", "float32 voltage\nfloat64 power_w",
                                        1)
    defs = parse_schema(schema, BS)
    path = tmp_path / "vendor.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(name=BS, encoding="ros2msg", data=schema.encode())
        cid = w.register_channel(topic="/eps/battery", message_encoding="cdr", schema_id=sid)
        for k in range(3):
            data = encode_message(defs, BS, {
                "header": {"stamp": {"sec": k, "nanosec": 0}, "frame_id": "battery"},
                "voltage": 24.0 + k, "power_w": 99.0, "current": -2.0, "charge": 15.0,
                "percentage": 0.75, "temperature": 11.0, "cell_voltage": [8.0, 8.0, 8.0 + k]})
            w.add_message(channel_id=cid, log_time=k * 1_000_000_000, data=data,
                          publish_time=k * 1_000_000_000)
        w.finish()
    got = read_bag_samples(path, interface=iface)
    assert got.samples == [("battery", float(k), (24.0 + k, -2.0, 15.0, 0.75, 11.0, 8.0, 8.0,
                                                  8.0 + k)) for k in range(3)]
