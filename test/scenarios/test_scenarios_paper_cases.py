# SPDX-License-Identifier: Apache-2.0
"""End-to-end acceptance on the packaged scenarios (simulated in-process, and through MCAP)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from spacecraft_fdi.bag.samples import replay_bag
from spacecraft_fdi.cli import main
from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.pipeline import resolve_arrs
from spacecraft_fdi.resources import config_path

PAPER_EXPECTED = {
    "case1": (["ARR7"], [["f_phi"]]),
    "case2": (["ARR8"], [["f_theta"]]),
    "case3": (["ARR4", "ARR5", "ARR6", "ARR7"], [["f1", "f3"]]),
    "case4": (["ARR4", "ARR5", "ARR6", "ARR7"], [["f1", "f3"]]),
    "case5": (["ARR1"], [["f_w1"]]),
}
# Detection delays (s) the README states; deterministic for the packaged seeds.
PAPER_DELAYS = {"case1": 0.6, "case2": 0.4, "case3": 0.2, "case4": 0.2, "case5": 0.7}


SEPARATING = config_path("selection_gyro_separating.yaml")
"""The gyro-separating ARR set; its runs, like the paper set's, come from the session's
``batch_summary`` (test/conftest.py: each run evaluated once per session)."""


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(PAPER_EXPECTED))
def test_paper_arrs_give_the_papers_patterns(simulated_case, batch_summary, case):
    _streams, onset = simulated_case(case)
    s = batch_summary("paper", case)
    fired, candidates = PAPER_EXPECTED[case]
    assert s["fired"] == fired
    assert s["candidates"] == candidates
    assert s["first_alarm_time"] >= onset       # nothing before the fault
    assert s["detection_delay"] == pytest.approx(PAPER_DELAYS[case], abs=0.15)


@pytest.mark.slow
@pytest.mark.parametrize(("case", "expected"), [("case3", [["f1"]]), ("case4", [["f3"]])])
def test_gyro_separating_set_isolates_gyro1_from_gyro3(simulated_case, batch_summary, case,
                                                       expected):
    _streams, onset = simulated_case(case)
    s = batch_summary(SEPARATING, case)
    assert s["candidates"] == expected
    assert s["first_alarm_time"] >= onset
    # The separating residual (README: 40 s / 100 s after onset, its block CUSUM; the
    # threshold test alone took 43 s / 107 s) is what names the gyro.
    separating = {"case3": "ARR12c", "case4": "ARR13c"}[case]
    when = min(a["time"] for a in s["alarms"] if a["residual"] == separating)
    assert when - onset == pytest.approx({"case3": 40.0, "case4": 100.0}[case], abs=2.0)


@pytest.mark.slow
def test_nominal_raises_no_alarm_two_seeds(batch_summary):
    for seed in (1, 2):
        s = batch_summary("paper", "nominal", seed=seed)
        assert s["fired"] == [] and s["candidates"] == [] and s["first_alarm_time"] is None


@pytest.mark.slow
def test_nominal_raises_no_alarm_ten_seeds(batch_summary):
    """Seeds 1 and 2 of the paper ARRs are test_nominal_raises_no_alarm_two_seeds (same runs,
    stricter checks); here the other eight, and all ten with the gyro-separating set."""
    for seed in range(1, 11):
        for arrs in (("paper", SEPARATING) if seed > 2 else (SEPARATING,)):
            s = batch_summary(arrs, "nominal", seed=seed)
            assert s["fired"] == [], (seed, s["alarms"])


@pytest.mark.slow
def test_replay_of_an_mcap_through_the_cli(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    from spacecraft_fdi.ros.simbag import write_sim_bag
    from spacecraft_fdi.sim import Simulator, load_sim_config
    from spacecraft_fdi.sim.scenario import scenario_from_dict

    sc = scenario_from_dict({"duration": 200.0, "seed": 3, "faults": [
        {"target": "uv_y", "type": "bias", "start": 120.0, "magnitude": 0.005}]})
    bag = tmp_path / "uvy.mcap"
    write_sim_bag(bag, Simulator(load_sim_config(), sc))
    out = tmp_path / "summary.json"
    assert main(["replay", str(bag), "--arrs", "paper", "--json", str(out)]) == 0
    s = json.loads(out.read_text())
    capsys.readouterr()
    assert main(["replay", str(bag), "--arrs", "paper", "--json", "-"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["fired"] == s["fired"]  # stdout holds the JSON alone
    assert "replayed" in captured.err and not (tmp_path / "-").exists()
    assert {"duration", "first_alarm_time", "fired", "alarms", "candidates",
            "detection_delay"} <= set(s)
    assert s["fired"] == ["ARR8"] and s["candidates"] == [["f_theta"]]
    assert s["fault_onset"] == pytest.approx(120.0)
    assert 0.0 <= s["detection_delay"] < 5.0
    assert s["alarms"][0] == {"residual": "ARR8", "time": s["first_alarm_time"]}
    assert s["duration"] == pytest.approx(199.9, abs=0.11)
    # the library call gives the same, streaming and batch
    cfg = FdiConfig.default(arrs=resolve_arrs("paper"))
    a = replay_bag(bag, config=cfg)
    b = replay_bag(bag, config=cfg, engine="batch")
    assert a.summary["fired"] == b.summary["fired"] == s["fired"]
    assert a.summary["alarms"] == b.summary["alarms"] == s["alarms"]
    ra = np.array([o.residuals for o in a.outputs])
    rb = np.array([o.residuals for o in b.outputs])
    assert np.allclose(ra, rb, rtol=0, atol=1e-9 * np.nanmax(np.abs(ra)), equal_nan=True)


def test_replay_results_bag_offers_the_thresholds_transient_local(tmp_path):
    """``replay --out`` writes what fdi_node would log: the latched thresholds channel says
    transient-local, so a replayed results bag delivers them to a late subscriber."""
    from rosbags.highlevel import AnyReader

    from spacecraft_fdi.ros.simbag import write_sim_bag
    from spacecraft_fdi.sim import Simulator, load_sim_config
    from spacecraft_fdi.sim.scenario import scenario_from_dict

    bag = tmp_path / "nom.mcap"
    write_sim_bag(bag, Simulator(load_sim_config(), scenario_from_dict(
        {"duration": 40.0, "seed": 3, "faults": []})))
    out = tmp_path / "results.mcap"
    assert main(["replay", str(bag), "--arrs", "paper", "--out", str(out)]) == 0
    with AnyReader([out]) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert [q.durability.name for q in qos["/fdi/thresholds"]] == ["TRANSIENT_LOCAL"]
    assert [q.durability.name for q in qos["/fdi/residuals"]] == ["VOLATILE"]


def test_replay_rejects_a_bag_without_sensor_topics(tmp_path):
    from spacecraft_fdi.bag import BagWriter
    from spacecraft_fdi.bag.samples import read_bag_samples
    from spacecraft_fdi.errors import BagError

    bag = tmp_path / "empty.mcap"
    with BagWriter(bag) as w:
        w.add_topic("/other", "std_msgs/msg/String")
    with pytest.raises(BagError, match="none of the topics"):
        read_bag_samples(bag)
