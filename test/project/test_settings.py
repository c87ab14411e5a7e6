# SPDX-License-Identifier: Apache-2.0
"""One declaration per core setting (issue 24): every place a setting appears agrees with it.

A core setting is an :class:`~spacecraft_fdi.contract.FdiConfig` field declared with
``contract.setting`` (default, range, unit, doc). Checked here against that declaration:
FdiConfig's own check, fdi_node's parameter table (default, range, type, description, when
writable), the command-line options (type, range, help, the value they set), config/fdi.yaml
and the docs/ros.md table (generated: up to date), the constructors that used to repeat the
defaults, the monitor-settings resolver's precedence, and the node's write rules and
``qos_overrides`` checks (in process; over DDS: test_ros_lifecycle.py).
"""

from __future__ import annotations

import argparse
import inspect
import math
import re
from dataclasses import fields

import pytest
import yaml
from conftest import ROOT

from spacecraft_fdi.contract import FdiConfig, Setting
from spacecraft_fdi.errors import ConfigError

SETTINGS = FdiConfig.settings()
RANGED = [name for name, s in SETTINGS.items() if s.range is not None]


def _parser() -> argparse.ArgumentParser:
    from spacecraft_fdi.cli._options import add_core_options

    parser = argparse.ArgumentParser()
    add_core_options(parser)
    return parser


def _outside(spec: Setting) -> list[float]:
    assert spec.range is not None
    low, high = spec.range
    step = 1 if spec.kind is int else max(abs(high), 1.0) * 1e-6
    return [low, high + step] if spec.low_open else [low - step, high + step]


# -- the declaration itself ------------------------------------------------------------------
def test_every_scalar_field_of_fdiconfig_is_a_declared_setting():
    """A new number or flag in FdiConfig must be declared with setting(...), or it would
    escape the node, the CLI and the docs."""
    scalar = {"float", "int", "bool", "str", "float | None", "int | None"}
    fields_ = {f.name for f in fields(FdiConfig) if f.type in scalar}
    assert fields_ == set(SETTINGS)
    for name, spec in SETTINGS.items():
        assert spec.name == name and spec.doc and spec.kind in (bool, int, float, str), name
        assert spec.default is None or type(spec.default) is spec.kind, name
        if spec.kind is str:
            assert spec.choices and spec.default in spec.choices, name   # words: choices
        elif spec.kind is not bool:
            assert spec.range is not None and spec.unit, name       # numbers: range and unit
        default = FdiConfig.default()
        assert getattr(default, name) == spec.default, name


@pytest.mark.parametrize("name", RANGED)
def test_fdiconfig_accepts_its_range_and_refuses_beyond(name):
    spec = SETTINGS[name]
    low, high = spec.range
    extra = {"max_staleness_s": 0.001} if name == "max_time_jump_s" else {}
    if not spec.low_open:
        FdiConfig.default(**{name: spec.kind(low)}, **extra)
    FdiConfig.default(**{name: spec.kind(high)},
                      **({"max_time_jump_s": 86400.0} if name == "max_staleness_s" else {}))
    for value in _outside(spec):
        with pytest.raises(ConfigError, match=rf"FdiConfig: {name} must be .* got"):
            FdiConfig.default(**{name: spec.kind(value)}, **extra)
    if spec.kind is float:
        with pytest.raises(ConfigError, match=rf"{name} must be a finite number"):
            FdiConfig.default(**{name: math.nan})


def test_a_word_setting_takes_its_choices_only():
    assert FdiConfig.default(native="python").native == "python"
    with pytest.raises(ConfigError, match="FdiConfig: native must be one of auto, native, "
                                          "python, got 'fast'"):
        FdiConfig.default(native="fast")
    args = _parser().parse_args(["--native", "python"])
    from spacecraft_fdi.cli._options import config_from_args

    assert config_from_args(args).native == "python"


def test_flags_are_booleans_and_the_cross_check_stays():
    with pytest.raises(ConfigError, match="FdiConfig: latch must be true or false, got 1"):
        FdiConfig.default(latch=1)
    with pytest.raises(ConfigError, match="max_time_jump_s must be larger than max_staleness_s"):
        FdiConfig.default(max_staleness_s=20.0)


def test_the_docstring_lists_the_declarations():
    doc = FdiConfig.__doc__ or ""
    for name, spec in SETTINGS.items():
        assert f"{name}: {spec.doc} (default {spec.default!r}" in doc, name


# -- fdi_node ----------------------------------------------------------------------------------
def test_node_parameters_are_the_declared_settings():
    from spacecraft_fdi.ros.fdi_node import CONFIG_PARAMS
    from spacecraft_fdi.ros.params import NODE_ONLY, PARAMS

    node_settings = [n for n, s in SETTINGS.items() if s.node]
    assert list(CONFIG_PARAMS) == node_settings
    assert set(PARAMS) == NODE_ONLY | set(node_settings)
    assert not NODE_ONLY & set(SETTINGS)          # node-only ones are declared once, there
    for name in node_settings:
        spec, param = SETTINGS[name], PARAMS[name]
        assert param.default == spec.default and type(param.default) is spec.kind, name
        assert param.range == spec.range, name
        assert param.description == spec.description, name
        assert param.unit == spec.unit and param.read_at == "configure", name
    # the filter settings are not node parameters: the thresholds file fixes them
    assert {n for n, s in SETTINGS.items() if not s.node} == {"filter_cutoff_hz", "leak_time_s"}


def test_node_descriptors_carry_the_declared_range_and_description():
    pytest.importorskip("rclpy")
    from rcl_interfaces.msg import ParameterType

    from spacecraft_fdi.ros.params import PARAMS, check_value, descriptor

    kinds = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
             float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
    for name, spec in SETTINGS.items():
        if not spec.node:
            continue
        d = descriptor(name, PARAMS[name])
        assert d.type == kinds[spec.kind] and d.description == spec.description, name
        assert not d.read_only and "read at configure" in d.additional_constraints, name
        if spec.range is not None:
            rng = d.floating_point_range or d.integer_range
            assert (rng[0].from_value, rng[0].to_value) == spec.range, name
            for value in _outside(spec):
                with pytest.raises(ConfigError):
                    check_value(name, spec.kind(value))
        if spec.choices is not None:
            assert all(c in d.additional_constraints for c in spec.choices), name
            with pytest.raises(ConfigError):
                check_value(name, "not-a-choice")


def test_node_values_reach_fdiconfig():
    from spacecraft_fdi.ros.fdi_node import make_config
    from spacecraft_fdi.ros.params import PARAMS

    values = {name: spec.default for name, spec in PARAMS.items()}
    changed = {"eval_rate_hz": 20.0, "isolation_settle_s": 5.0, "late_confirm_s": 0.0,
               "latch": True, "max_diagnosis_cardinality": 3}
    config = make_config({**values, **changed})
    for name, value in changed.items():
        assert getattr(config, name) == value, name


# -- command line ------------------------------------------------------------------------------
def test_cli_options_take_type_range_and_help_from_the_declaration():
    from spacecraft_fdi.cli._options import SETTING_OPTIONS, config_from_args

    parser = _parser()
    actions = {a.dest: a for a in parser._actions}
    numeric = {dest for dest, a in actions.items() if a.type is not None}
    assert numeric <= set(SETTING_OPTIONS)         # no number with a range of its own
    assert set(SETTING_OPTIONS.values()) >= {"eval_rate_hz", "persistence_on", "latch",
                                             "filter_cutoff_hz", "leak_time_s"}
    for dest, name in SETTING_OPTIONS.items():
        spec, action = SETTINGS[name], actions[dest]
        assert spec.doc.split(";")[0] in action.help, dest
        if spec.kind is bool:
            assert action.const is True and action.default is None, dest
            assert getattr(config_from_args(parser.parse_args([action.option_strings[0]])),
                           name) is True
            continue
        if spec.kind is str:
            assert tuple(action.choices) == spec.choices and action.default is None, dest
            assert f"(default {spec.default}" in action.help, dest
            for word in spec.choices:
                args = parser.parse_args([action.option_strings[0], word])
                assert getattr(config_from_args(args), name) == word, dest
            continue
        assert action.type.setting == name, dest
        if spec.default is not None:
            shown = f"{spec.default:g}" if spec.kind is float else str(spec.default)
            assert f"(default {shown}" in action.help, dest
        else:
            assert "FilterSpec" in action.help, dest          # its default, by name
        low, high = spec.range
        inside = [high] if spec.low_open else [low, high]
        for value in inside:
            assert action.type(str(spec.kind(value))) == value, dest
        for value in _outside(spec):
            with pytest.raises(argparse.ArgumentTypeError):
                action.type(str(spec.kind(value)))
        flag = action.option_strings[0]
        # the option sets that setting (filter settings: any value below the rate's Nyquist)
        value = spec.kind(high) if name not in ("filter_cutoff_hz", "eval_rate_hz") else \
            spec.kind(1.0)
        extra = ["--rate", "20"] if name == "filter_cutoff_hz" else []
        args = parser.parse_args([flag, str(value), *extra])
        if name == "max_staleness_s":
            args.max_time_jump = 86400.0
        assert getattr(config_from_args(args), name) == value, dest
    defaults = config_from_args(parser.parse_args([]))
    for name in SETTINGS:
        assert getattr(defaults, name) == SETTINGS[name].default, name


def test_cli_filter_defaults_are_filterspec_s():
    from spacecraft_fdi.fdi.pipeline import DEFAULT_CUTOFF_HZ, DEFAULT_LEAK_S
    from spacecraft_fdi.residuals.compile import FilterSpec

    assert (DEFAULT_CUTOFF_HZ, DEFAULT_LEAK_S) == (FilterSpec().cutoff_hz,
                                                   FilterSpec().leak_time_s)


# -- generated files ---------------------------------------------------------------------------
def test_params_file_and_docs_table_are_up_to_date():
    """config/fdi.yaml and docs/ros.md's table are generated from the declarations
    (``python -m spacecraft_fdi.ros.params --write``)."""
    from spacecraft_fdi.ros.params import PARAMS, commented_params_file, docs_with_table, main

    shipped = (ROOT / "config" / "fdi.yaml").read_text(encoding="utf-8")
    assert shipped == commented_params_file()
    docs = (ROOT / "docs" / "ros.md").read_text(encoding="utf-8")
    assert docs == docs_with_table(docs)
    assert main([str(ROOT)]) == 0
    values = yaml.safe_load(shipped)["/**"]["ros__parameters"]
    for name, spec in SETTINGS.items():
        if spec.node:
            assert values[name] == spec.default and name in PARAMS, name
    section = docs.split("## Parameters", 1)[1].split("\n## ", 1)[0]
    for name, spec in SETTINGS.items():
        if spec.node:
            assert f"| `{name}` |" in section and spec.description in section, name


def test_docs_markers_missing_is_a_clear_error():
    from spacecraft_fdi.ros.params import docs_with_table

    with pytest.raises(ConfigError, match=r"docs/ros\.md: the markers"):
        docs_with_table("# no table here\n")


# -- constructors that used to repeat defaults ---------------------------------------------------
def test_no_constructor_default_disagrees_with_the_declaration():
    from spacecraft_fdi.detection.detector import Detector
    from spacecraft_fdi.fdi.batch import DEFAULT_JUMP_NS

    sig = inspect.signature(Detector.__init__).parameters
    for name in ("on", "off", "latch", "settle_s", "eval_rate_hz", "episode_reset_s",
                 "max_cardinality", "late_confirm_s"):
        assert sig[name].default is inspect.Parameter.empty, name     # keyword required
        assert sig[name].kind is inspect.Parameter.KEYWORD_ONLY, name
    assert DEFAULT_JUMP_NS == round(SETTINGS["max_time_jump_s"].default * 1e9)


def test_the_pipeline_s_detector_gets_every_setting():
    from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs

    config = FdiConfig.default(arrs=resolve_arrs("paper"), thresholds=None,
                               episode_reset_s=12.0, late_confirm_s=7.0, isolation_settle_s=3.0,
                               max_diagnosis_cardinality=3, persistence_on=4)
    det = build_pipeline(config).make_detector()
    assert (det.reset_s, det.late_confirm_s, det.settle_s, det.max_cardinality) == \
        (12.0, 7.0, 3.0, 3)
    assert det.rate == config.eval_rate_hz


# -- monitor settings: one resolver, one precedence ------------------------------------------
def test_monitor_settings_precedence(tmp_path):
    """defaults < thresholds file < interface < limits file, field by field."""
    from dataclasses import replace

    from spacecraft_fdi.contract import Channel
    from spacecraft_fdi.detection.limits import Limits
    from spacecraft_fdi.detection.monitors import ChannelSettings
    from spacecraft_fdi.fdi.pipeline import MONITOR_PRECEDENCE, resolve_monitor_settings
    from spacecraft_fdi.interface import load_interface

    assert MONITOR_PRECEDENCE == ("defaults", "thresholds file", "interface", "limits file")
    iface = load_interface()
    gyro = iface.stream("gyro")
    g1 = replace(gyro.channels[0], range=(-3.0, 3.0),
                 monitor={"lsb": 1e-5, "repeat": 4})
    chans: tuple[Channel, ...] = (g1, *gyro.channels[1:])
    iface = replace(iface, streams=tuple(replace(s, channels=chans) if s.name == "gyro" else s
                                         for s in iface.streams))
    defaults = ChannelSettings("g1")
    calibrated = [ChannelSettings("g1", lsb=1e-6, noise_sigma=2e-4, frozen_samples=80),
                  ChannelSettings("g2", noise_sigma=1e-4)]
    site = Limits(plausibility={"g1": (-2.0, 2.0)}, monitors={"g1": {"repeat": 6}},
                  path=tmp_path / "limits.yaml")
    g1s, g2s = resolve_monitor_settings(calibrated, interface=iface, limits=site)
    assert g1s.noise_window == defaults.noise_window                       # defaults
    assert (g1s.noise_sigma, g1s.frozen_samples) == (2e-4, 80)             # thresholds file
    assert g1s.lsb == 1e-5                                                 # interface
    assert (g1s.repeat, g1s.range) == (6, (-2.0, 2.0))                     # limits file
    assert g2s.noise_sigma == 1e-4 and g2s.range == iface.plausibility.get("g2")
    (only,) = resolve_monitor_settings(calibrated[:1], interface=iface)
    assert (only.repeat, only.range) == (4, (-3.0, 3.0))                   # no limits file
    bad = Limits(plausibility={}, monitors={"g1": {"repeat": 0}}, path=tmp_path / "lim.yaml")
    with pytest.raises(ConfigError, match=r"lim\.yaml: monitors\.g1: .*repeat"):
        resolve_monitor_settings(calibrated, interface=iface, limits=bad)


# -- the node's write rules and qos_overrides ------------------------------------------------
def test_write_refusals_name_the_transition_to_make():
    from spacecraft_fdi.ros.params import PARAMS, WRITABLE_IN, write_refusal

    assert write_refusal("eval_rate_hz", PARAMS["eval_rate_hz"], "active") == \
        "'eval_rate_hz' is read at configure: deactivate and cleanup first"
    assert write_refusal("eval_rate_hz", PARAMS["eval_rate_hz"], "inactive") == \
        "'eval_rate_hz' is read at configure: cleanup first"
    assert write_refusal("qos_depth", PARAMS["qos_depth"], "active") == \
        "'qos_depth' is read at activate: deactivate first"
    assert write_refusal("qos_depth", PARAMS["qos_depth"], "inactive") is None
    assert write_refusal("diagnostics_period_s", PARAMS["diagnostics_period_s"], "active") is None
    assert "configuring" in write_refusal("model", PARAMS["model"], "configuring")
    for name, spec in PARAMS.items():
        for state in ("unconfigured", "inactive", "active"):
            assert (write_refusal(name, spec, state) is None) == \
                (state in WRITABLE_IN[spec.read_at]), (name, state)


@pytest.mark.parametrize(("name", "value", "match"), [
    ("qos_overrides./gyro.subscription.reliability", "reliable", None),
    ("qos_overrides./gyro.subscription.depth", 50, None),
    ("qos_overrides./fdi/flags.publisher.history", "keep_all", None),
    ("qos_overrides./gyr.subscription.reliability", "reliable",
     r"fdi_node has no subscription on /gyr \(subscriptions: /gyro"),
    ("qos_overrides./gyro.publisher.reliability", "reliable", "no publisher on /gyro"),
    ("qos_overrides./gyro.subscription.durability", "transient_local",
     "policy 'durability' cannot be overridden"),
    ("qos_overrides./gyro.subscription.reliability", "sure", "reliability must be one of"),
    ("qos_overrides./gyro.subscription.depth", -1, "depth must be an integer"),
    ("qos_overrides./gyro.reliability", "reliable", "expected qos_overrides.<topic>"),
    ("qos_overrides./gyro.reader.reliability", "reliable", "neither 'publisher' nor"),
])
def test_qos_override_names_and_values_are_checked(name, value, match):
    from spacecraft_fdi.ros.params import qos_override_error

    got = qos_override_error(name, value, subscriptions=["/gyro", "/wheels"],
                             publishers=["/fdi/flags", "/diagnostics"])
    if match is None:
        assert got is None
    else:
        assert got is not None and re.search(match, got), got


@pytest.mark.ros
def test_node_writes_follow_the_lifecycle_in_process():
    """Unconfigured: a pipeline parameter is writable and read at configure; active: refused
    with the reason; read-only at start: autostart (rclpy's own refusal)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.lifecycle import TransitionCallbackReturn
    from rclpy.parameter import Parameter

    from spacecraft_fdi.ros.fdi_node import FdiNode

    ok = TransitionCallbackReturn.SUCCESS
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = FdiNode(context=ctx, parameter_overrides=[
            Parameter("qos_overrides./gyro.subscription.reliability", value="reliable"),
            Parameter("qos_overrides./fdi/flags.publisher.depth", value=3)])
        try:
            (res,) = node.set_parameters([Parameter("eval_rate_hz", value=20.0)])
            assert res.successful, res.reason
            (res,) = node.set_parameters([Parameter("eval_rate_hz", value=5000.0)])
            assert not res.successful
            (res,) = node.set_parameters([Parameter("autostart", value=False)])
            assert not res.successful and "read-only" in res.reason
            # the thresholds are calibrated at 10 Hz: configure says so, and stays unconfigured
            assert node.trigger_configure() != ok
            assert "calibrated at eval_rate_hz=10.0" in (node.error or "")
            res = node.set_parameters_atomically([Parameter("eval_rate_hz", value=10.0),
                                                  Parameter("isolation_settle_s", value=4.0)])
            assert res.successful, res.reason
            assert node.trigger_configure() == ok
            assert node.config.isolation_settle_s == 4.0
            (res,) = node.set_parameters([Parameter("isolation_settle_s", value=5.0)])
            assert not res.successful and res.reason == \
                "'isolation_settle_s' is read at configure: cleanup first"
            (res,) = node.set_parameters([Parameter("qos_depth", value=20)])
            assert res.successful, res.reason                   # read at activate
            assert node.trigger_activate() == ok
            (res,) = node.set_parameters([Parameter("isolation_settle_s", value=5.0)])
            assert not res.successful and res.reason == \
                "'isolation_settle_s' is read at configure: deactivate and cleanup first"
            (res,) = node.set_parameters([Parameter("diagnostics_period_s", value=2.0)])
            assert res.successful and node.builder.diagnostics_period_s == 2.0
            from rclpy.qos import ReliabilityPolicy

            sub = next(s for s in node._subs if s.topic_name == "/gyro")
            assert sub.qos_profile.reliability == ReliabilityPolicy.RELIABLE
            assert sub.qos_profile.depth == 20
            other = next(s for s in node._subs if s.topic_name == "/wheels")
            assert other.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
            assert node._pubs["flags"].qos_profile.depth == 3
            assert node.get_parameter("qos_overrides./gyro.subscription.reliability").value \
                == "reliable"
        finally:
            node.close()
            node.destroy_node()
    finally:
        ctx.try_shutdown()


@pytest.mark.ros
def test_a_model_set_while_unconfigured_brings_its_topics():
    """``model`` written while unconfigured: configure reads the new interface, and its
    ``topics.<stream>`` parameters replace the old ones."""
    import rclpy
    from rclpy.context import Context
    from rclpy.lifecycle import TransitionCallbackReturn
    from rclpy.parameter import Parameter

    from spacecraft_fdi.resources import config_path
    from spacecraft_fdi.ros.fdi_node import FdiNode

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = FdiNode(context=ctx)
        try:
            assert node.has_parameter("topics.gyro")
            model = config_path("models/skewed_gyros.yaml")
            # a missing selection file fails configure after the interface was read (no
            # residual generation in this test)
            res = node.set_parameters_atomically([
                Parameter("model", value=str(model)),
                Parameter("selection", value="/nonexistent/selection.yaml")])
            assert res.successful, res.reason
            assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
            assert "parameter 'selection': no such file" in (node.error or "")
            assert not node.has_parameter("topics.gyro")
            assert node.get_parameter("topics.gyro_bus").value == "/gyro_bus"
            assert set(node.input_topics) == {"gyro_bus", "star_tracker", "torque_cmd"}
            assert node.interface is not None and node.interface.name == "skewed_gyros"
            (res,) = node.set_parameters([Parameter("topics.gyro_bus", value="/bus2")])
            assert res.successful, res.reason                    # read at activate
        finally:
            node.close()
            node.destroy_node()
    finally:
        ctx.try_shutdown()


@pytest.mark.ros
def test_a_qos_override_for_no_topic_of_the_node_is_refused():
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from spacecraft_fdi.ros.fdi_node import FdiNode

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        with pytest.raises(ConfigError, match=r"unknown parameter 'qos_overrides\./gyr\."
                                              r"subscription\.reliability': fdi_node has no "
                                              r"subscription on /gyr"):
            FdiNode(context=ctx, parameter_overrides=[
                Parameter("qos_overrides./gyr.subscription.reliability", value="reliable")])
    finally:
        ctx.try_shutdown()
