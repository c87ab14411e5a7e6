# SPDX-License-Identifier: Apache-2.0
"""Interface files (issue 14 part 1): validation errors, the probe's file, the field paths, and
the two source checks that keep the online side model-driven: no probe name outside ``sim/``
and the packaged config, and imports that run ros -> bag -> core only."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest
import yaml
from conftest import ROOT

from spacecraft_fdi.contract import ComponentState, ResidualState, StampSource, StreamState
from spacecraft_fdi.errors import ConfigError, InterfaceError
from spacecraft_fdi.interface import (
    check_path,
    interface_from_dict,
    interface_path_for,
    load_interface,
    parse_path,
)
from spacecraft_fdi.interface.msgtypes import LAYOUTS, SUPPORTED
from spacecraft_fdi.model import load_model
from spacecraft_fdi.resources import config_path, packaged_model_path
from spacecraft_fdi.sim import names as sim_names

PROBE = config_path("interfaces", "deep_space_probe.yaml")


def _probe_dict() -> dict:
    return yaml.safe_load(PROBE.read_text(encoding="utf-8"))


def _write(tmp_path: Path, data: dict) -> Path:
    f = tmp_path / "iface.yaml"
    f.write_text(yaml.safe_dump(data), encoding="utf-8")
    return f


def test_the_probe_interface_fits_the_probe_model_and_matches_its_simulator():
    iface = load_interface(PROBE, model=load_model())
    assert dict(iface.streams_table) == dict(sim_names.STREAMS)
    assert dict(iface.component_table) == dict(sim_names.COMPONENTS)
    assert iface.stream("wheels").channels[0].path.key == sim_names.WHEEL_JOINTS[0]
    assert interface_path_for(packaged_model_path()) == PROBE


def test_enums_are_their_words():
    assert ResidualState.FAULT == "FAULT" and str(StreamState.STALE) == "STALE"
    assert f"{ComponentState.SUSPECT:>8}" == " SUSPECT"
    assert [s.value for s in ResidualState] == ["OK", "PENDING", "FAULT", "STALE", "INVALID"]


def _mutate(path: tuple, value):
    data = _probe_dict()
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


BAD = [
    (("streams", "gyro", "fields", "g1", "path"), "angular_velocity.w",
     r"streams\.gyro\.fields\.g1: sensor_msgs/msg/Imu has no field 'angular_velocity\.w'"),
    (("streams", "gyro", "type"), "sensor_msgs/msg/Foo",
     r"streams\.gyro\.type: unsupported message type 'sensor_msgs/msg/Foo'"),
    (("streams", "uv_sensor", "fields", "phi_u", "path"), "vector",
     r"streams\.uv_sensor\.fields\.phi_u: .*'vector' is a geometry_msgs/msg/Vector3"),
    (("streams", "wheels", "fields", "varpi1", "path"), "velocity",
     r"field 'velocity' is an array \(float64\[\]\); name an entry"),
    (("streams", "torque_cmd", "fields", "ux", "path"), "vector[wheel1]",
     r"'vector' is a geometry_msgs/msg/Vector3, not an array"),
    (("streams", "gyro", "fields", "g1", "path"), "orientation_covariance[9]",
     r"index 9 out of the float64\[9\] array"),
    (("streams", "gyro", "fields", "g1", "path"), "header.frame_id",
     r"field 'header\.frame_id' is a string, not a number"),
    (("streams", "gyro", "fields", "g1", "path"), "angular velocity.x",
     r"'angular velocity' is not NAME, NAME\[INDEX\] or NAME\[KEY\]"),
    (("streams", "gyro", "topic"), "gyro topic",
     r"streams\.gyro\.topic: not a ROS topic name: 'gyro topic'"),
    (("streams", "gyro", "stamp"), "arrival",
     r"streams\.gyro\.stamp: must be 'header' or 'receipt'"),
    (("streams", "gyro", "rate_hz"), -1.0, r"streams\.gyro\.rate_hz: must be positive"),
    (("streams", "gyro", "colour"), "red", r"streams\.gyro: unknown key\(s\) \['colour'\]"),
    (("streams", "gyro", "fields", "g1", "range"), [1.0, -1.0],
     r"fields\.g1\.range: needs lo < hi"),
    (("streams", "gyro", "fields", "g1", "monitor"), {"rial": 0.1},
     r"fields\.g1\.monitor: unknown setting\(s\) \['rial'\]"),
    (("streams", "gyro", "fields", "g2", "path"), "angular_velocity.x",
     r"fields\.g2: field 'angular_velocity\.x' also carries 'g1'"),
    (("streams", "gyro", "topic"), "/uv_sensor",
     r"streams\.uv_sensor\.topic: '/uv_sensor' is also stream 'gyro''s topic"),
    (("components", "gyro2", "fault"), "f1", r"components\.gyro2\.fault: fault 'f1' is also"),
    (("components", "gyro1", "fault_types"), ["wobble"], r"components\.gyro1\.fault_types"),
    (("streams",), KeyError, r"missing key 'streams'"),
    (("model",), "bad name!", r"model: must be a name"),
]


@pytest.mark.parametrize(("path", "value", "match"), BAD,
                         ids=[".".join(map(str, b[0])) + f"={b[1]!r}" for b in BAD])
def test_a_bad_interface_is_one_line_naming_the_file_stream_and_field(tmp_path, path, value,
                                                                       match):
    f = _write(tmp_path, _mutate(path, value))
    with pytest.raises(InterfaceError, match=match) as exc:
        load_interface(f)
    assert str(f) in str(exc.value) and "\n" not in str(exc.value)


def test_two_streams_for_one_signal_are_refused(tmp_path):
    data = _probe_dict()
    data["streams"]["uv_sensor"]["fields"]["g1"] = "vector.z"
    with pytest.raises(InterfaceError, match=r"streams\.uv_sensor\.fields\.g1: signal 'g1' is "
                       r"also carried by stream 'gyro' \(one stream per signal\)"):
        load_interface(_write(tmp_path, data))


@pytest.mark.parametrize(("edit", "match"), [
    (lambda d: d["streams"]["gyro"]["fields"].update(wx="orientation.x"),
     r"fields\.wx: 'wx' is an unknown signal of model deep_space_probe"),
    (lambda d: d["streams"]["gyro"]["fields"].update(g9="orientation.y"),
     r"fields\.g9: 'g9' is not a signal of model deep_space_probe"),
    (lambda d: d["streams"]["torque_cmd"]["fields"].pop("uz"),
     r"streams: no stream carries the model's signal\(s\) uz"),
    (lambda d: d["components"]["gyro1"].update(fault="f9"),
     r"components\.gyro1\.fault: 'f9' is not a fault of model deep_space_probe"),
    (lambda d: d["components"]["gyro1"].update(signal="wx"),
     r"components\.gyro1\.signal: no stream carries 'wx'"),
])
def test_an_interface_that_does_not_fit_the_model_names_the_misfit(tmp_path, edit, match):
    data = _probe_dict()
    edit(data)
    with pytest.raises(InterfaceError, match=match):
        load_interface(_write(tmp_path, data), model=load_model())


def test_a_headerless_type_takes_receipt_stamps_and_refuses_a_header_stamp(tmp_path):
    raw = {"name": "bus", "model": "m", "streams": {"bus": {
        "topic": "/bus", "type": "std_msgs/msg/Float64MultiArray",
        "fields": {"a": "data[0]", "b": "data[3]"}}}}
    iface = interface_from_dict(raw)
    assert iface.stream("bus").stamp is StampSource.RECEIPT
    raw["streams"]["bus"]["stamp"] = "header"
    with pytest.raises(InterfaceError, match=r"streams\.bus\.stamp: std_msgs/msg/"
                       r"Float64MultiArray has no header: use 'receipt'"):
        interface_from_dict(raw)


def test_a_model_without_an_interface_beside_it_is_a_clear_error(tmp_path):
    from spacecraft_fdi.fdi.core import FdiConfig, FdiCore

    models = tmp_path / "models"
    models.mkdir()
    model = models / "probe_copy.yaml"
    model.write_bytes(packaged_model_path().read_bytes())
    cfg = FdiConfig.for_model(model, selection=config_path("selection.yaml"))
    with pytest.raises(ConfigError, match=r"probe_copy\.yaml: no interface file beside the "
                       r"model \(.*interfaces/probe_copy\.yaml\); give one"):
        FdiCore(cfg)


def test_field_paths_parse_and_check():
    assert parse_path("velocity[wheel 1]").key == "wheel 1"
    check_path("sensor_msgs/msg/JointState", parse_path("effort[rw4]"))
    check_path("std_msgs/msg/Float64MultiArray", parse_path("data[12]"))
    with pytest.raises(ValueError, match=r"a \[KEY\] selects by the message's 'name' sequence"):
        check_path("std_msgs/msg/Float64MultiArray", parse_path("data[x]"))
    with pytest.raises(ValueError, match=r"allowed on the last step only"):
        parse_path("data[0].x")


def test_the_message_layouts_are_the_installed_definitions():
    """``msgtypes.LAYOUTS`` (ROS-free, used to check field paths) equals the installed message
    classes' fields, so a path that passes the check exists in a real message."""
    pytest.importorskip("rclpy")
    for msgtype in SUPPORTED:
        pkg, _, name = msgtype.split("/")
        cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
        fields = cls.get_fields_and_field_types()
        assert set(fields) == set(LAYOUTS[msgtype]), msgtype


# -- source checks ---------------------------------------------------------------------------

PKG = ROOT / "spacecraft_fdi"


def _probe_names() -> set[str]:
    iface = load_interface(PROBE)
    names = set(iface.stream_names) | set(iface.topics.values())
    names |= {c.signal for s in iface.streams for c in s.channels}
    names |= {c.path.key for s in iface.streams for c in s.channels if c.path.key}
    names |= {c.name for c in iface.components}
    # the model's equation groups are model vocabulary (its file names them), even where a
    # group is called like a stream ("gyro", "wheels")
    return names - {eq.group for eq in load_model().equations}


def _literals(tree: ast.AST) -> list[tuple[int, str]]:
    """String constants that are not docstrings."""
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = getattr(node, "body", [])
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docs.add(id(body[0].value))
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            docs.add(id(node.value))          # attribute docstrings
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def test_no_module_outside_sim_names_a_probe_signal_topic_joint_or_component():
    names = _probe_names()
    found = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG)
        if rel.parts[0] == "sim":
            continue
        for line, text in _literals(ast.parse(path.read_text(encoding="utf-8"))):
            if text in names:
                found.append(f"{rel}:{line}: {text!r}")
    assert not found, "probe names outside sim/ (read them from the interface):\n" + \
        "\n".join(found)


LAYERS = {"ros": 2, "bag": 1}


def _layer(module: str) -> int | None:
    parts = module.split(".")
    if parts[0] != "spacecraft_fdi" or len(parts) < 2:
        return None
    return LAYERS.get(parts[1], 0)


def test_imports_run_ros_to_bag_to_core_only():
    """The core imports neither bag/ nor ros/, bag/ never imports ros/ (no bag <-> ros cycle),
    at module level or inside functions. cli/, demo and campaign glue are entry points (they
    may import any layer)."""
    entry = {"cli", "demo.py", "__main__.py"}
    bad = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG)
        if rel.parts[0] in entry:
            continue
        mine = LAYERS.get(rel.parts[0], 0)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            mods = []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                mods = [node.module]
            elif isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            for m in mods:
                layer = _layer(m)
                if layer is not None and layer > mine:
                    bad.append(f"{rel}:{node.lineno}: imports {m}")
    assert not bad, "\n".join(bad)


def test_interface_command_checks_prints_and_writes_a_params_file(tmp_path, capsys):
    from spacecraft_fdi.cli import main

    model = ROOT / "config" / "models" / "skewed_gyros.yaml"
    out = tmp_path / "skewed_fdi.yaml"
    assert main(["interface", str(model), "--params-file", str(out), "--json",
                 str(tmp_path / "i.json")]) == 0
    text = capsys.readouterr().out
    assert "interface skewed_gyros" in text and "/gyro_bus" in text and "data[3]" in text
    params = yaml.safe_load(out.read_text(encoding="utf-8"))["/**"]["ros__parameters"]
    assert set(params["topics"]) == {"gyro_bus", "star_tracker", "torque_cmd"}
    assert Path(params["model"]) == model.resolve()
    assert params["eval_rate_hz"] == 10.0


def test_interface_command_refuses_a_misfit_in_one_line(tmp_path, capsys):
    from spacecraft_fdi.cli import main

    data = _probe_dict()
    del data["streams"]["torque_cmd"]
    bad = _write(tmp_path, data)
    assert main(["interface", "--interface", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no stream carries the model's signal(s) ux, uy, uz" in err[0]



def test_a_short_sequence_and_a_missing_receipt_time_are_clear_message_errors():
    """The codec's strict paths for the new field kinds: an index past a sequence's end, and a
    header-less sample without its receipt time."""
    pytest.importorskip("rclpy")
    from std_msgs.msg import Float64MultiArray

    from spacecraft_fdi.bag.convert import StreamCodec
    from spacecraft_fdi.errors import MessageError

    iface = interface_from_dict({"name": "bus", "model": "m", "streams": {"bus": {
        "topic": "/bus", "type": "std_msgs/msg/Float64MultiArray",
        "fields": {"a": "data[0]", "b": "data[3]"}}}})
    codec = StreamCodec(iface.stream("bus"))
    with pytest.raises(MessageError, match=r"topic '/bus': field 'data' has 2 entries, "
                       r"'data\[3\]' needs 4"):
        codec.decode(Float64MultiArray(data=[1.0, 2.0]), receipt_ns=5)
    with pytest.raises(MessageError, match=r"topic '/bus': std_msgs/msg/Float64MultiArray has "
                       r"no header; the sample needs a receipt time"):
        codec.decode(Float64MultiArray(data=[1.0, 2.0, 3.0, 4.0]))
    assert codec.decode(Float64MultiArray(data=[1.0, 2.0, 3.0, 4.0]), receipt_ns=5) == \
        (5, (1.0, 4.0))
    assert list(codec.encode(7, (1.0, 4.0)).data) == [1.0, 0.0, 0.0, 4.0]


def test_interface_command_on_a_full_disk_is_one_line(capsys):
    from spacecraft_fdi.cli import main

    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    assert main(["interface", "--params-file", "/dev/full"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "/dev/full: cannot write the params file" in err[0]


@pytest.mark.parametrize("rate", [0, -1e-5, 0.5, True, "1e-5", ".nan"])
def test_a_bad_failure_rate_names_the_component(tmp_path, rate):
    data = _probe_dict()
    data["components"]["gyro2"]["failure_rate"] = float("nan") if rate == ".nan" else rate
    with pytest.raises(InterfaceError, match=r"components\.gyro2\.failure_rate: must be a "
                                             r"number in \(0, 0\.01\] \(failures per hour\)"):
        load_interface(_write(tmp_path, data))


def test_failure_rates_reach_the_diagnosis_and_break_a_tie(tmp_path):
    """Gyro 1 vs gyro 3 (paper case 3): tied with the default priors; a gyro 3 ten times as
    failure-prone ranks first, whichever comes first in the files."""
    from spacecraft_fdi.contract import FdiConfig
    from spacecraft_fdi.fdi.pipeline import build_pipeline

    data = _probe_dict()
    data["components"]["gyro3"]["failure_rate"] = 1.0e-4
    iface = tmp_path / "iface.yaml"
    iface.write_text(yaml.safe_dump(data), encoding="utf-8")
    base = build_pipeline(FdiConfig.default())
    pipe = build_pipeline(FdiConfig.default(interface=iface))
    assert pipe.failure_rates == {"f3": 1.0e-4}
    assert base.failure_rates == {}
    fired = {"ARR4", "ARR5", "ARR6", "ARR7"}
    for p, best, tied in ((base, ("f1",), True), (pipe, ("f3",), False)):
        det = p.make_detector()
        det.episode = set(fired)
        ds = det._diagnoses((), settled=False)
        assert ds[0].faults == best and ds[0].tied is tied, ds


def test_a_process_fault_component_names_no_signal_and_gets_no_sensor_hypothesis(tmp_path):
    """Issue 22 item 5: wheel 1's fault f_w1 is a friction torque (a process fault); without a
    signal the unit has no sensor hypothesis, no channel monitor names it, and its status
    comes from the candidates alone."""
    from spacecraft_fdi.contract import FdiConfig, StreamState
    from spacecraft_fdi.fdi.core import component_status
    from spacecraft_fdi.fdi.pipeline import build_pipeline

    data = _probe_dict()
    del data["components"]["wheel1"]["signal"]
    data["components"]["wheel2"]["signal"] = None
    iface = load_interface(_write(tmp_path, data), model=load_model())
    unit = next(c for c in iface.components if c.name == "wheel1")
    assert unit.signal == "" and next(c for c in iface.components
                                      if c.name == "wheel2").signal == ""
    pipe = build_pipeline(FdiConfig.default(interface=tmp_path / "iface.yaml"))
    assert "f_w1.sensor" not in pipe.faults and "f_w2.sensor" not in pipe.faults
    assert "f_w3.sensor" in pipe.faults                 # wheel 3 still names its tachometer
    assert "varpi1" not in pipe.signal_fault and pipe.signal_fault["varpi3"] == "f_w3.sensor"
    status = component_status({s: StreamState.STALE for s in iface.stream_names},
                              (("f_w1",),), iface)
    assert status["wheel1"] == "FAULT" and status["wheel3"] == "STALE"


def test_no_sensor_hypothesis_duplicates_a_real_sensor_fault():
    """A process fault naming the measured signal its unit's current sensor reports: the
    sensor's own fault already is that signal's sensor fault, so nothing is invented."""
    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.fdi.derivation import sensor_hypotheses
    from spacecraft_fdi.model.loader import model_from_dict
    from spacecraft_fdi.residuals.generate import generate_residual

    model = model_from_dict({
        "name": "array", "parameters": {"n": 4.0, "R": 0.5},
        "signals": {"unknown": ["I"], "measured": ["y_I", "i_s", "V"], "inputs": []},
        "faults": ["f_string", "f_isens"],
        "equations": [
            {"id": "E1", "lhs": "I", "expr": "I = n*i_s - f_string"},
            {"id": "E2", "lhs": "y_I", "expr": "y_I = I + f_isens"},
            {"id": "E3", "lhs": "V", "expr": "V = R*I"},
        ]})
    arrs = [Arr("A1", ("E1", "E2"), ("f_string", "f_isens"), ()),
            Arr("A2", ("E1", "E3"), ("f_string",), ())]
    residuals = [generate_residual(model, a) for a in arrs]
    signature = {a.id: a.faults for a in arrs}
    both = sensor_hypotheses(model, arrs, residuals, signature,
                             [("f_string", "y_I"), ("f_isens", "y_I")])
    assert both == {}                       # f_isens covers y_I: no f_string.sensor
    alone = sensor_hypotheses(model, arrs, residuals, signature, [("f_string", "y_I")])
    assert list(alone) == ["f_string.sensor"]   # without the sensor's unit it is needed
