# SPDX-License-Identifier: Apache-2.0
"""Recovery tables (validation, one clear error per bad input) and the rule engine
(persistence, margin interlock, no action from INVALID/STALE, once/repeat, priority), and the
replay's actions (issue 27 item 2)."""

from __future__ import annotations

import json
from types import MappingProxyType

import pytest
import yaml
from conftest import ROOT

from spacecraft_fdi.contract import FdiOutput, ResidualState, StreamState
from spacecraft_fdi.detection.diagnosis import Diagnosis, EpisodeChange
from spacecraft_fdi.errors import ConfigError, MessageError
from spacecraft_fdi.recovery import FiredAction, RecoveryEngine, load_recovery_table
from spacecraft_fdi.recovery.table import ActionKind, Policy, recovery_table_path_for
from spacecraft_fdi.results import ACTION_SCHEMA, validate

FAULTS = ("f1", "f2", "f3", "f_phi", "f_w1", "f_w1.sensor")
COMPONENTS = {"gyro1": ("f1", "g1"), "gyro2": ("f2", "g2"), "gyro3": ("f3", "g3"),
              "uv_x": ("f_phi", "phi_u"), "wheel1": ("f_w1", "varpi1"), "bus": ("f_b", "")}


def _table(tmp_path, doc, name="probe.yaml"):
    p = tmp_path / name
    p.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc, sort_keys=False))
    return load_recovery_table(p, faults=(*FAULTS, "f_b"), components=COMPONENTS)


def _rule(**over):
    r = {"name": "r1", "when": {"component": "gyro2"}, "action": {"kind": "exclude_sensor"}}
    r.update(over)
    return r


# -- table validation -----------------------------------------------------------------------
def test_packaged_table_loads_against_the_packaged_interface():
    from spacecraft_fdi.fdi import FdiConfig
    from spacecraft_fdi.fdi.pipeline import build_pipeline
    from spacecraft_fdi.recovery import table_for_pipeline

    pipe = build_pipeline(FdiConfig.default())
    t = table_for_pipeline(pipe)
    assert t is not None and t.path == ROOT / "config" / "recovery" / "deep_space_probe.yaml"
    assert {r.action.kind for r in t.rules} >= {ActionKind.EXCLUDE_SENSOR,
                                                 ActionKind.SWITCH_UNIT}
    assert recovery_table_path_for(ROOT / "config" / "models" / "deep_space_probe.yaml") == t.path


def test_a_good_table_with_every_field(tmp_path):
    t = _table(tmp_path, {"version": 1, "interlock": {"margin": 0.3, "settle_s": 2.0},
                          "rules": [_rule(persistence=3, policy="repeat", repeat_period_s=5.0,
                                          priority=7),
                                    {"name": "safe", "when": {"fault": ["f_w1"], "type": "bias",
                                                              "confirmed_s": 4,
                                                              "episode": "settled"},
                                     "action": {"kind": "safe_mode"}},
                                    {"name": "sw", "when": {"component": "wheel1"},
                                     "action": {"kind": "switch_unit", "to": "wheel4"}},
                                    {"name": "cmd", "when": {"component": "bus"},
                                     "action": {"kind": "command", "command": "power cycle"}}]})
    assert t.margin == 0.3 and t.settle_s == 2.0
    r = t.rules[0]
    assert (r.persistence, r.policy, r.repeat_period_s, r.priority) == (3, Policy.REPEAT, 5.0, 7)
    assert t.rules[2].when.faults == ("f_w1", "f_w1.sensor")   # a unit: both hypotheses


@pytest.mark.parametrize("doc,match", [
    ("[1, 2]", r"probe.yaml: must be a mapping with 'rules', got list"),
    ({"rules": []}, r"probe.yaml:1: 'rules' must be a non-empty list"),
    ({"rules": [_rule()], "extra": 1}, r"table: unknown key\(s\) \['extra'\]"),
    ({"version": 2, "rules": [_rule()]}, r"version must be 1, got 2"),
    ({"interlock": [1], "rules": [_rule()]}, r"interlock must be a mapping"),
    ({"interlock": {"margin": 1.5}, "rules": [_rule()]},
     r"interlock: margin must be a number in \[0, 1\], got 1.5"),
    ({"interlock": {"settle_s": -1}, "rules": [_rule()]}, r"interlock: settle_s must be"),
    ({"interlock": {"marg": 0.1}, "rules": [_rule()]}, r"interlock: unknown key\(s\) \['marg'\]"),
    ({"rules": ["x"]}, r"rules\[0\] must be a mapping"),
    ({"rules": [_rule(name="")]}, r"rules\[0\]: 'name' must be a non-empty string"),
    ({"rules": [_rule(), _rule()]}, r":\d+: rule 'r1': duplicate rule name"),
    ({"rules": [_rule(when=None)]}, r"rule 'r1': 'when' must be a mapping"),
    ({"rules": [_rule(when={"type": "RAIL"})]},
     r"rule 'r1': when: give exactly one of 'component' and 'fault'"),
    ({"rules": [_rule(when={"component": "gyro9"})]},
     r"rule 'r1': when: unknown component 'gyro9' \(components: gyro1"),
    ({"rules": [_rule(when={"fault": "f9"})]}, r"rule 'r1': when: unknown fault 'f9'"),
    ({"rules": [_rule(when={"component": "gyro2", "type": "STUCK"})]},
     r"rule 'r1': when: type must be one of any, residual, FROZEN"),
    ({"rules": [_rule(when={"component": "gyro2", "confirmed_s": "2 s"})]},
     r"rule 'r1': when: confirmed_s must be a number in \[0, 1e\+07\], got '2 s'"),
    ({"rules": [_rule(when={"component": "gyro2", "episode": "closed"})]},
     r"rule 'r1': when: episode must be one of open, settled, got 'closed'"),
    ({"rules": [_rule(when={"component": "gyro2", "unit": "x"})]},
     r"rule 'r1': when: unknown key\(s\) \['unit'\]"),
    ({"rules": [_rule(action="exclude")]}, r"rule 'r1': 'action' must be a mapping"),
    ({"rules": [_rule(action={"kind": "reboot"})]},
     r"rule 'r1': action: kind must be one of exclude_sensor, switch_unit, safe_mode, command"),
    ({"rules": [_rule(action={"kind": "switch_unit"})]},
     r"rule 'r1': action: switch_unit needs 'to'"),
    ({"rules": [_rule(action={"kind": "command"})]}, r"rule 'r1': action: command needs 'command'"),
    ({"rules": [_rule(action={"kind": "safe_mode", "target": "gyro1"})]},
     r"rule 'r1': action: safe_mode takes no target"),
    ({"rules": [_rule(action={"kind": "exclude_sensor", "target": "gyro7"})]},
     r"rule 'r1': action: unknown target 'gyro7'"),
    ({"rules": [_rule(action={"kind": "exclude_sensor", "target": "bus"})]},
     r"rule 'r1': action: exclude_sensor target 'bus' has no measured signal"),
    ({"rules": [_rule(when={"component": "bus"})]},
     r"rule 'r1': action: exclude_sensor of the matched unit, but \['bus'\] has no measured"),
    ({"rules": [_rule(action={"kind": "command", "command": "a\nb"})]},
     r"rule 'r1': action: command must be a non-empty one-line string"),
    ({"rules": [_rule(action={"kind": "exclude_sensor", "color": 1})]},
     r"rule 'r1': action: unknown key\(s\) \['color'\]"),
    ({"rules": [_rule(persistence=0)]}, r"rule 'r1': persistence must be an integer in 1..100000"),
    ({"rules": [_rule(persistence=True)]}, r"rule 'r1': persistence must be an integer"),
    ({"rules": [_rule(priority=-1)]}, r"rule 'r1': priority must be an integer in 0..1000"),
    ({"rules": [_rule(policy="twice")]}, r"rule 'r1': policy must be one of once, repeat"),
    ({"rules": [_rule(repeat_period_s=3.0)]}, r"rule 'r1': repeat_period_s needs policy: repeat"),
    ({"rules": [_rule(policy="repeat", repeat_period_s=0)]},
     r"rule 'r1': repeat_period_s must be a number in \(0, 1e\+07\]"),
    ({"rules": [_rule(colour="red")]}, r"rule 'r1': unknown key\(s\) \['colour'\]"),
])
def test_a_bad_table_is_one_line_naming_file_and_rule(tmp_path, doc, match):
    with pytest.raises(ConfigError, match=match) as exc:
        _table(tmp_path, doc)
    assert "\n" not in str(exc.value) and "probe.yaml" in str(exc.value)


def test_unreadable_and_non_yaml_tables_name_the_file(tmp_path):
    with pytest.raises(ConfigError, match=r"missing.yaml: cannot read"):
        load_recovery_table(tmp_path / "missing.yaml", faults=FAULTS, components=COMPONENTS)
    with pytest.raises(ConfigError, match=r"bad.yaml"):
        _table(tmp_path, "rules: [a: b: c]\n", name="bad.yaml")
    with pytest.raises(ConfigError, match=r"dup.yaml.*duplicate"):
        _table(tmp_path, "rules: []\nrules: []\n", name="dup.yaml")


def test_a_model_with_a_bad_table_beside_it_fails_with_the_table_named(tmp_path):
    from spacecraft_fdi.fdi import FdiConfig
    from spacecraft_fdi.fdi.pipeline import build_pipeline
    from spacecraft_fdi.recovery import table_for_pipeline

    pipe = build_pipeline(FdiConfig.default())
    bad = tmp_path / "t.yaml"
    bad.write_text(yaml.safe_dump({"rules": [_rule(when={"component": "gyro5"})]}))
    with pytest.raises(ConfigError, match=r"t.yaml:\d+: rule 'r1': when: unknown component"):
        table_for_pipeline(pipe, bad)


# -- the engine ------------------------------------------------------------------------------
OK_STREAMS = MappingProxyType({"gyro": StreamState.OK, "wheels": StreamState.OK})


def _out(t, best=("f2",), *, posterior=1.0, runner=None, tied=False, streams=OK_STREAMS,
         states=(ResidualState.FAULT, ResidualState.OK), support=None, episode=0.0,
         history=(), estimates=None):
    diags = ()
    if best is not None:
        sup = support or {f: ("ARR5", "monitor:g2:RAIL") for f in best}
        diags = (Diagnosis(best, support=sup, posterior=posterior, tied=tied),)
        if runner is not None:
            diags += (Diagnosis(runner[0], support={f: ("ARR5",) for f in runner[0]},
                                posterior=runner[1], rank=1, tied=tied),)
    return FdiOutput(stamp_s=t, residuals=(0.0, 0.0), thresholds=(1.0, 1.0), states=states,
                     fired=(), candidates=(), support={}, stream_status=streams,
                     component_status={}, diagnoses=diags,
                     episode_start=episode if best is not None else None, history=history,
                     estimates=estimates or {})


def _engine(tmp_path, *rules, **top):
    return RecoveryEngine(_table(tmp_path, {**top, "rules": list(rules)}))


def _run(eng, outs):
    return [(a.stamp_s, a.rule, a.target) for o in outs for a in eng.step(o)]


def test_persistence_counts_consecutive_ticks_and_a_break_restarts_it(tmp_path):
    eng = _engine(tmp_path, _rule(persistence=3))
    ticks = [_out(0.1), _out(0.2), _out(0.3, best=None), _out(0.4), _out(0.5), _out(0.6),
             _out(0.7)]
    assert _run(eng, ticks) == [(0.6, "r1", "gyro2")]


def test_no_action_from_a_stale_or_invalid_stream_or_residual(tmp_path):
    eng = _engine(tmp_path, _rule(persistence=2))
    stale = MappingProxyType({"gyro": StreamState.STALE, "wheels": StreamState.OK})
    invalid = MappingProxyType({"gyro": StreamState.OK, "wheels": StreamState.INVALID})
    ticks = [_out(0.1), _out(0.2, streams=stale), _out(0.3),
             _out(0.4, states=(ResidualState.INVALID, ResidualState.OK)), _out(0.5),
             _out(0.6, streams=invalid), _out(0.7, states=(ResidualState.FAULT,
                                                            ResidualState.STALE))]
    assert _run(eng, ticks) == []
    assert eng.stats["blocked_state"] == 4 and "STALE" in (eng.last_block or "")
    assert _run(eng, [_out(0.8), _out(0.9)]) == [(0.9, "r1", "gyro2")]


def test_the_margin_interlock(tmp_path):
    eng = _engine(tmp_path, _rule(), interlock={"margin": 0.5})
    # 0.7 vs 0.3: a lead of 0.4 < 0.5; tied diagnoses never act
    assert _run(eng, [_out(0.1, posterior=0.7, runner=(("f1",), 0.3)),
                      _out(0.2, posterior=0.5, runner=(("f1",), 0.5), tied=True),
                      _out(0.3, best=("f2",), tied=True)]) == []
    assert eng.stats["blocked_margin"] == 3
    got = [a for a in eng.step(_out(0.4, posterior=0.8, runner=(("f1",), 0.2)))]
    assert [(a.target, round(a.margin, 9)) for a in got] == [("gyro2", 0.6)]


def test_the_margin_is_configurable(tmp_path):
    eng = _engine(tmp_path, _rule(), interlock={"margin": 0.3})
    assert _run(eng, [_out(0.1, posterior=0.7, runner=(("f1",), 0.3))]) == [(0.1, "r1", "gyro2")]


def test_once_fires_once_and_repeat_fires_again_after_a_break_or_a_period(tmp_path):
    ticks = [_out(0.1), _out(0.2), _out(0.3, best=None), _out(0.4), _out(0.5)]
    assert _run(_engine(tmp_path, _rule()), ticks) == [(0.1, "r1", "gyro2")]
    assert _run(_engine(tmp_path, _rule(policy="repeat")), ticks) == [
        (0.1, "r1", "gyro2"), (0.4, "r1", "gyro2")]
    held = [_out(round(0.1 * k, 1)) for k in range(1, 8)]
    assert [t for t, _r, _g in _run(_engine(tmp_path, _rule(policy="repeat",
                                                            repeat_period_s=0.3)), held)] == [
        0.1, 0.4, 0.7]


def test_priority_orders_the_actions_and_preempts_the_same_target(tmp_path):
    eng = _engine(tmp_path, _rule(name="low", priority=1),
                  _rule(name="high", priority=9,
                        action={"kind": "command", "command": "reset gyro"}),
                  {"name": "safe", "when": {"component": "gyro2"},
                   "action": {"kind": "safe_mode"}, "priority": 5})
    acts = eng.step(_out(0.1))
    assert [(a.rule, a.kind.value, a.target) for a in acts] == [
        ("high", "command", "gyro2"), ("safe", "safe_mode", "")]
    assert eng.stats["preempted"] == 1
    assert eng.step(_out(0.2)) == ()     # 'low' counts as done (once)


def test_confirmation_time_type_and_episode_state(tmp_path):
    eng = _engine(tmp_path, _rule(when={"component": "gyro2", "confirmed_s": 0.15}))
    ticks = [_out(0.1), _out(0.2), _out(0.3, best=("f1",)), _out(0.4), _out(0.5), _out(0.6)]
    assert _run(eng, ticks) == [(0.6, "r1", "gyro2")]        # best since 0.4 (0.3 broke it)
    frozen = _engine(tmp_path, _rule(when={"component": "gyro2", "type": "FROZEN"}))
    assert _run(frozen, [_out(0.1)]) == []
    rail = _engine(tmp_path, _rule(when={"component": "gyro2", "type": "RAIL"}))
    assert _run(rail, [_out(0.1)]) == [(0.1, "r1", "gyro2")]
    bias = _engine(tmp_path, _rule(when={"component": "gyro2", "type": "bias"}))
    assert _run(bias, [_out(0.1), _out(0.2, estimates={"f2": {"shape": "bias"}})]) == [
        (0.2, "r1", "gyro2")]
    res = _engine(tmp_path, _rule(when={"component": "gyro2", "type": "residual"}))
    assert _run(res, [_out(0.1, support={"f2": ("monitor:g2:RAIL",)}), _out(0.2)]) == [
        (0.2, "r1", "gyro2")]
    settled = _engine(tmp_path, _rule(when={"component": "gyro2", "episode": "settled"}),
                      interlock={"settle_s": 0.5})
    hist = (EpisodeChange(0.2, ("ARR5",), (), ("f2",)),)
    assert _run(settled, [_out(0.3, history=hist), _out(0.6, history=hist),
                          _out(0.7, history=hist)]) == [(0.7, "r1", "gyro2")]


def test_a_fired_action_is_schema_valid_json_and_decodes(tmp_path):
    eng = _engine(tmp_path, _rule())
    (a,) = eng.step(_out(0.1))
    doc = json.loads(a.to_text())
    validate(doc, ACTION_SCHEMA)
    assert FiredAction.from_json(doc) == a
    assert doc["schema"] == "spacecraft_fdi/action/1" and doc["seq"] == 1
    with pytest.raises(MessageError, match=r"recovery action: action: "):
        FiredAction.from_json({**doc, "action": "explode"})


def test_the_schema_agrees_with_jsonschema(tmp_path):
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((ROOT / "config" / "schemas" / "action.schema.json").read_text())
    (a,) = _engine(tmp_path, _rule()).step(_out(0.1))
    jsonschema.validate(a.to_json(), schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**a.to_json(), "seq": 0}, schema)


# -- replay -----------------------------------------------------------------------------------
def test_replay_fires_the_packaged_tables_actions_the_same_in_both_engines():
    from spacecraft_fdi.fdi import FdiConfig
    from spacecraft_fdi.fdi.batch import interleave
    from spacecraft_fdi.fdi.replay import BagSamples, replay_samples
    from spacecraft_fdi.sim import load_sim_config
    from spacecraft_fdi.sim.names import STREAMS
    from spacecraft_fdi.sim.scenario import scenario_from_dict
    from spacecraft_fdi.sim.simulator import simulate

    sc = scenario_from_dict({"duration": 130.0, "seed": 5, "faults": [
        {"target": "gyro2", "type": "saturation", "start": 100.0, "magnitude": 0.02}]})
    res = simulate(load_sim_config(), sc, truth=False)
    streams = {s: (d.stamps_ns, d.values) for s, d in res.streams.items()}
    data = BagSamples(samples=interleave(streams), table=dict(STREAMS))
    got = {}
    for engine in ("stream", "batch"):
        r = replay_samples(data, config=FdiConfig.default(), engine=engine, keep_outputs=False)
        got[engine] = [a.to_json() for a in r.actions]
    assert got["stream"] == got["batch"]
    first = got["stream"][0]
    assert (first["action"], first["target"], first["rule"]) == (
        "exclude_sensor", "gyro2", "gyro_monitor_exclude")
    assert 100.0 < first["stamp"] <= 100.5
    off = replay_samples(data, config=FdiConfig.default(), recovery=False, keep_outputs=False)
    assert off.actions == []
