# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi simulate --model M --interface I --scenario S --out X.mcap``: the
model-driven simulator's bag, read back with the independent reader rosbags."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from spacecraft_fdi.cli import main
from spacecraft_fdi.interface import load_interface
from spacecraft_fdi.modelsim import run_model_scenario
from spacecraft_fdi.resources import packaged_model_path

pytestmark = pytest.mark.venv("rosbags")

TANK_MODEL = {
    "name": "tank",
    "parameters": {"A": 2.0, "k": 0.3},
    "signals": {"unknown": ["h", "q"], "measured": ["y_h", "y_T"], "inputs": ["u"]},
    "faults": ["f_h", "f_leak"],
    "equations": [
        {"id": "E1", "lhs": "y_h", "expr": "y_h = h + f_h"},
        {"id": "E2", "lhs": "q", "expr": "q = k*h"},
        {"id": "E3", "lhs": "h", "expr": "A*der(h) = u - q - f_leak"},
        {"id": "E4", "lhs": "y_T", "expr": "y_T = 290 + q"},
    ],
}
TANK_INTERFACE = {
    "name": "tank",
    "model": "tank",
    "streams": {
        "level": {"topic": "/tank/level", "type": "sensor_msgs/msg/FluidPressure",
                  "frame_id": "tank", "fields": {"y_h": {"path": "fluid_pressure", "unit": "m"}}},
        "temperature": {"topic": "/tank/temperature", "type": "sensor_msgs/msg/Temperature",
                        "fields": {"y_T": "temperature"}},
        "command": {"topic": "/tank/inflow", "type": "std_msgs/msg/Float64MultiArray",
                    "fields": {"u": "data[1]"}},
    },
    "components": {
        "level_sensor": {"fault": "f_h", "signal": "y_h", "hardware_id": "LT-1"},
        "tank_wall": {"fault": "f_leak", "signal": "y_h"},
    },
}
TANK_SCENARIO = {
    "duration": 3.0, "rate_hz": 10.0, "seed": 4, "initial": {"h": 1.0},
    "inputs": {"u": {"profile": "step", "t": 1.0, "before": 0.3, "after": 0.6}},
    "noise": {"y_h": 0.01},
    "faults": [{"fault": "f_h", "type": "bias", "start": 2.0, "magnitude": 0.25}],
}
PROBE_SCENARIO = {
    "duration": 2.0, "rate_hz": 10.0, "seed": 2, "level": "system",
    "initial": {"wx": 1e-4, "varpi1": 40.0},
    "inputs": {"ux": 1e-3, "uy": {"profile": "sine", "amplitude": 1e-3, "period_s": 4.0},
               "uz": 0.0},
    "noise": {"g1": 1e-6, "phi_u": 1e-5},
    "faults": [{"fault": "f3", "type": "drift", "start": 0.5, "magnitude": 1e-5}],
}


def dump(path: Path, data: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def read_back(bag: Path) -> tuple[dict, dict]:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        types = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        msgs: dict[str, list] = {}
        for conn, log_time, raw in reader.messages():
            msgs.setdefault(conn.topic, []).append((log_time,
                                                    reader.deserialize(raw, conn.msgtype)))
    return types, msgs


def test_cli_writes_a_probe_model_bag_that_rosbags_reads(tmp_path, capsys):
    sc = dump(tmp_path / "probe.yaml", PROBE_SCENARIO)
    out = tmp_path / "probe.mcap"
    assert main(["simulate", "--model", str(packaged_model_path()), "--scenario", str(sc),
                 "--out", str(out)]) == 0
    assert "model deep_space_probe (level system) scenario probe seed 2, 20 samples" in \
        capsys.readouterr().out
    types, msgs = read_back(out)
    assert types == {"/gyro": ("sensor_msgs/msg/Imu", 20),
                     "/uv_sensor": ("geometry_msgs/msg/Vector3Stamped", 20),
                     "/wheels": ("sensor_msgs/msg/JointState", 20),
                     "/torque_cmd": ("geometry_msgs/msg/Vector3Stamped", 20),
                     "/truth/faults": ("diagnostic_msgs/msg/DiagnosticArray", 20),
                     "/truth/states": ("std_msgs/msg/Float64MultiArray", 20)}
    result = run_model_scenario(None, dump(tmp_path / "again.yaml", PROBE_SCENARIO))
    k = 13
    log_time, imu = msgs["/gyro"][k]
    assert log_time == result.stamps_ns[k] == 1_300_000_000
    assert (imu.header.stamp.sec, imu.header.stamp.nanosec) == (1, 300_000_000)
    assert imu.header.frame_id == "body" and imu.orientation_covariance[0] == -1.0
    assert imu.angular_velocity.x == result.signals["g1"][k]
    assert imu.angular_velocity.z == result.signals["g3"][k] == \
        result.truth["wz"][k] + result.faults["f3"][k]
    assert result.faults["f3"][k] == pytest.approx(8e-6, rel=1e-12)
    _t, wheels = msgs["/wheels"][k]
    assert list(wheels.name) == ["wheel1", "wheel2", "wheel3"]
    np.testing.assert_array_equal(wheels.velocity, [result.signals[f"varpi{i}"][k]
                                                    for i in (1, 2, 3)])
    assert msgs["/torque_cmd"][k][1].vector.y == result.signals["uy"][k]
    _t, diag = msgs["/truth/faults"][k]
    status = {s.name: s for s in diag.status}
    assert list(status) == [f"truth/{c.name}" for c in load_interface().components]
    g3 = {kv.key: kv.value for kv in status["truth/gyro3"].values}
    assert g3 == {"active": "1", "deviation": repr(float(result.faults["f3"][k]))}
    assert status["truth/gyro3"].level == 2
    assert {kv.key: kv.value for kv in status["truth/gyro1"].values}["active"] == "0"
    _t, states = msgs["/truth/states"][k]
    assert [d.label for d in states.layout.dim] == list(result.states)
    np.testing.assert_array_equal(states.data, [result.truth[s][k] for s in result.states])


def test_cli_writes_a_new_model_with_its_own_interface_and_types(tmp_path, capsys):
    model = dump(tmp_path / "config" / "models" / "tank.yaml", TANK_MODEL)
    dump(tmp_path / "config" / "interfaces" / "tank.yaml", TANK_INTERFACE)  # found beside it
    sc = dump(tmp_path / "tank_leak.yaml", TANK_SCENARIO)
    out = tmp_path / "tank.mcap"
    assert main(["simulate", "--model", str(model), "--scenario", str(sc), "--out", str(out),
                 "--compression", "lz4"]) == 0
    types, msgs = read_back(out)
    assert {t: m for t, (m, _n) in types.items()} == {
        "/tank/level": "sensor_msgs/msg/FluidPressure",
        "/tank/temperature": "sensor_msgs/msg/Temperature",
        "/tank/inflow": "std_msgs/msg/Float64MultiArray",
        "/truth/faults": "diagnostic_msgs/msg/DiagnosticArray",
        "/truth/states": "std_msgs/msg/Float64MultiArray"}
    result = run_model_scenario(model, sc)
    level = [m.fluid_pressure for _t, m in msgs["/tank/level"]]
    np.testing.assert_array_equal(level, result.signals["y_h"])
    assert msgs["/tank/level"][0][1].header.frame_id == "tank"
    noise = np.array(level) - result.truth["h"] - result.faults["f_h"]
    assert 0.0 < np.std(noise) < 0.03
    inflow = [(t, list(m.data)) for t, m in msgs["/tank/inflow"]]
    assert inflow[10] == (1_000_000_000, [0.0, 0.6]) and inflow[9][1] == [0.0, 0.3]
    temps = [m.temperature for _t, m in msgs["/tank/temperature"]]
    np.testing.assert_allclose(temps, 290.0 + 0.3 * result.truth["h"], rtol=1e-15)
    log_time, diag = msgs["/truth/faults"][25]     # unchanged truth: re-stamped bytes
    assert log_time == 2_500_000_000
    assert (diag.header.stamp.sec, diag.header.stamp.nanosec) == (2, 500_000_000)
    sensor, wall = diag.status
    assert (sensor.name, sensor.hardware_id, wall.hardware_id) == \
        ("truth/level_sensor", "LT-1", "tank_wall")
    assert [kv.value for kv in sensor.values] == ["1", "0.25"]
    assert [kv.value for kv in wall.values] == ["0", "0.0"]
    assert [d.label for d in msgs["/truth/states"][0][1].layout.dim] == ["h"]
    # --no-truth and an explicit --interface
    assert main(["simulate", "--model", str(model), "--interface",
                 str(tmp_path / "config" / "interfaces" / "tank.yaml"), "--scenario", str(sc),
                 "--no-truth", "--out", str(out)]) == 0
    assert set(read_back(out)[0]) == {"/tank/level", "/tank/temperature", "/tank/inflow"}


def test_cli_model_errors_exit_2_with_one_line(tmp_path, capsys):
    model = dump(tmp_path / "config" / "models" / "tank.yaml", TANK_MODEL)
    dump(tmp_path / "config" / "interfaces" / "tank.yaml", TANK_INTERFACE)
    bad = dump(tmp_path / "bad.yaml", {**TANK_SCENARIO, "inputs": {}})
    out = str(tmp_path / "x.mcap")
    assert main(["simulate", "--model", str(model), "--scenario", str(bad), "--out", out]) == 2
    assert "bad.yaml: field 'inputs': no profile for input(s) u of model tank" in \
        capsys.readouterr().err
    sc = dump(tmp_path / "ok.yaml", TANK_SCENARIO)
    assert main(["simulate", "--model", str(model), "--scenario", str(sc), "--config",
                 "x.yaml", "--out", out]) == 2
    assert "--config is the probe simulator's configuration" in capsys.readouterr().err
    assert main(["simulate", "--scenario", "nominal", "--interface", "i.yaml",
                 "--out", out]) == 2
    assert "--interface needs --model" in capsys.readouterr().err
    assert main(["simulate", "--model", str(model), "--scenario", str(sc), "--max-duration",
                 "1", "--out", out]) == 2
    assert "ok.yaml: field 'duration' (3 s) exceeds --max-duration (1 s)" in \
        capsys.readouterr().err
    assert main(["simulate", "--model", str(model), "--interface",
                 str(tmp_path / "none.yaml"), "--scenario", str(sc), "--out", out]) == 2
    assert "none.yaml" in capsys.readouterr().err
    assert not Path(out).exists()
