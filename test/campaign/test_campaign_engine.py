# SPDX-License-Identifier: Apache-2.0
"""Campaign engine: LocalCluster = serial record for record, resume, failures recorded, outputs.

Kept tiny (2 shared cores): 300 s runs, onset 100 s. The packaged smoke campaign runs once
serially (module fixture); the LocalCluster test compares against it.
"""

from __future__ import annotations

import json
import math
import textwrap

import pytest

pytest.importorskip("distributed", reason="the campaign extra (pip install "
                    "'spacecraft_fdi[campaign]') is not installed")

from spacecraft_fdi.campaign.engine import RECORDS, read_records, run_campaign
from spacecraft_fdi.campaign.run import comparable
from spacecraft_fdi.campaign.spec import load_campaign
from spacecraft_fdi.campaign.stats import clopper_pearson, poisson_upper
from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import CampaignError

TINY = """\
name: tiny
duration: 300.0
onset: 100.0
seeds: [1]
configurations:
  - {name: paper, arrs: paper}
faults:
  - {targets: [uv_y], type: bias, sizes: {large: 5.0e-3}}
  - {targets: [gyro1], type: saturation, sizes: {medium: 1.0e-3}}
  - {targets: [wheel1], type: friction, sizes: {large: 5.0e-3}}
nominal: {count: 2, duration: 300.0, first_seed: 1000}
"""


@pytest.fixture(scope="module")
def smoke_serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke_serial")
    outcome = run_campaign(load_campaign("smoke"), out, workers=0, progress=False)
    return out, outcome


@pytest.fixture(scope="module")
def tiny_serial(tmp_path_factory):
    """The tiny campaign run serially once for the module (figures off): the reference records
    of the resume, ambiguity-group, scheduler and killed-worker tests. A record depends only on
    its run spec and configuration (campaign/run.py, "Determinism") and ``max_runs=n`` runs
    the first n runs (test_resume_after_interruption), so a shorter serial reference is
    :func:`_first` of this one."""
    d = tmp_path_factory.mktemp("tiny_serial")
    (d / "tiny.yaml").write_text(TINY, encoding="utf-8")
    return run_campaign(load_campaign(d / "tiny.yaml"), d / "out", workers=0, progress=False,
                        figures=False)


def _first(outcome, n):
    """The records of the first ``n`` runs of a campaign outcome."""
    return [r for r in outcome.records if r["index"] < n]


@pytest.fixture
def tiny(tmp_path):
    p = tmp_path / "tiny.yaml"
    p.write_text(TINY, encoding="utf-8")
    return load_campaign(p)


@pytest.mark.slow
def test_smoke_serial_outputs(smoke_serial):
    import pyarrow.parquet as pq

    out, outcome = smoke_serial
    c = load_campaign("smoke")
    assert outcome.ran == len(c.runs) and outcome.failed == 0 and outcome.remaining == 0
    assert len(outcome.records) == len(c.runs) * len(c.configurations)
    table = pq.read_table(out / "runs.parquet").to_pylist()
    assert len(table) == len(outcome.records)
    assert [r["run_id"] for r in table] == [r["run_id"] for r in outcome.records]
    by = {(r["run_id"], r["configuration"]): r for r in table}
    large = by[("faults[0]/uv_y/bias/large/seed1", "paper")]
    assert large["detected"] and large["fired"] == ["ARR8"] and large["first_residual"] == "ARR8"
    assert large["best_diagnosis"] == ["f_theta"] and large["correct_isolation"]
    assert 0 < large["detection_delay_s"] < 5
    assert json.loads(large["estimates"]) == {} or isinstance(json.loads(large["estimates"]), dict)
    nominal = [r for r in table if r["kind"] == "nominal"]
    assert nominal and all(r["false_alarms"] == 0 and r["detected"] is None for r in nominal)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["runs"] == len(c.runs)
    assert list(summary["configurations"]) == ["paper", "selection", "gyro_separating"]
    fa = summary["configurations"]["paper"]["nominal"]
    assert fa["false_alarms"] == 0 and fa["hours"] == pytest.approx(600 / 3600, rel=1e-3)
    assert fa["upper95_per_h"] == pytest.approx(-math.log(0.05) / fa["hours"], rel=1e-4)
    figs = {p.name for p in (out / "figures").glob("*.png")}
    assert {"detection_paper.png", "confusion_paper.png", "delays.png", "comparison.png",
            "false_alarms.png"} <= figs


@pytest.mark.slow
def test_local_cluster_equals_serial_record_for_record(smoke_serial, tmp_path):
    out, serial = smoke_serial
    cluster = run_campaign(load_campaign("smoke"), tmp_path / "cluster", workers=2,
                           progress=False, figures=False)
    assert cluster.ran == serial.ran
    assert comparable(cluster.records) == comparable(serial.records)
    # what is on disk too (completion order differs; the sorted records do not)
    assert comparable(read_records(tmp_path / "cluster")) == comparable(read_records(out))


@pytest.mark.slow
def test_resume_after_interruption(tiny, tiny_serial, tmp_path):
    full = tiny_serial
    out = tmp_path / "part"
    first = run_campaign(tiny, out, workers=0, max_runs=2, progress=False, figures=False)
    assert (first.ran, first.remaining) == (2, len(tiny.runs) - 2)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["runs"] == 2
    # a kill in the middle of a write leaves a torn last line: dropped, the run re-done
    with (out / RECORDS).open("a", encoding="utf-8") as fh:
        fh.write('{"run_id": "faults[2]/wheel1/fri')
    with pytest.raises(CampaignError, match=r"already holds campaign records.*--resume"):
        run_campaign(tiny, out, workers=0, progress=False)
    seen = []
    rest = run_campaign(tiny, out, workers=0, resume=True, progress=False, figures=False,
                        on_records=seen.append)
    assert (rest.skipped, rest.ran, rest.remaining) == (2, len(tiny.runs) - 2, 0)
    assert {r[0]["run_id"] for r in seen} == {r.run_id for r in tiny.runs[2:]}
    assert comparable(rest.records) == comparable(full.records)
    again = run_campaign(tiny, out, workers=0, resume=True, progress=False, figures=False)
    assert again.ran == 0 and again.skipped == len(tiny.runs)


@pytest.mark.slow
def test_resume_refuses_another_campaign(tiny, tmp_path):
    out = tmp_path / "o"
    run_campaign(tiny, out, workers=0, max_runs=1, progress=False, figures=False)
    other = tmp_path / "other.yaml"
    other.write_text(TINY.replace("seeds: [1]", "seeds: [2]"), encoding="utf-8")
    with pytest.raises(CampaignError, match=r"campaign\.json: written by a different campaign"):
        run_campaign(load_campaign(other), out, workers=0, resume=True, progress=False)


def test_torn_record_in_the_middle_is_an_error(tmp_path):
    (tmp_path / RECORDS).write_text('{"run_id": "a"}\nnot json\n{"run_id": "b"}\n')
    with pytest.raises(CampaignError, match=r"records\.jsonl:2: not a campaign record"):
        read_records(tmp_path)


@pytest.mark.slow
def test_paper_ambiguity_group_counts_as_correct(tiny_serial):
    out = tiny_serial
    gyro = next(r for r in out.records if r["run_id"] == "faults[1]/gyro1/saturation/medium/seed1")
    assert gyro["detected"] and gyro["candidates"] == [["f1", "f3"]]
    assert gyro["best_diagnosis"] == ["f1", "f3"] or gyro["isolation_source"] == "diagnoses"
    assert gyro["correct_isolation"] is True and gyro["exact_isolation"] is True


def test_a_run_that_raises_is_recorded_with_its_error(tmp_path):
    # a thresholds file calibrated at another rate: building that configuration raises in the
    # worker; its records carry the error, the other configuration's records are normal
    from spacecraft_fdi.resources import config_path

    text = config_path("thresholds.yaml").read_text(encoding="utf-8")
    bad = tmp_path / "thresholds_5hz.yaml"
    bad.write_text(text.replace("eval_rate_hz: 10.0", "eval_rate_hz: 5.0"), encoding="utf-8")
    assert bad.read_text() != text
    camp = tmp_path / "c.yaml"
    camp.write_text(textwrap.dedent(f"""\
        duration: 150.0
        onset: 100.0
        configurations:
          - {{name: paper, arrs: paper}}
          - {{name: broken, arrs: paper, thresholds: {bad}}}
        faults:
          - {{targets: [uv_y], type: bias, sizes: {{large: 5.0e-3}}}}
        nominal: {{count: 1, duration: 150.0}}
        """), encoding="utf-8")
    c = load_campaign(camp)
    serial = run_campaign(c, tmp_path / "s", workers=0, progress=False, figures=False)
    assert serial.failed == 2 and serial.ran == 2
    broken = [r for r in serial.records if r["configuration"] == "broken"]
    assert all(r["error"].startswith("ConfigError: ") and "eval_rate_hz=5.0" in r["error"]
               for r in broken)
    assert all(r["detected"] is None and r["wall_time_s"] >= 0 for r in broken)
    # the run's own fault: a run failure, not retried (issue 23)
    assert all(r["failure"] == "run" and r["attempts"] == 1 for r in broken)
    ok = [r for r in serial.records if r["configuration"] == "paper"]
    assert all(r["error"] is None for r in ok) and ok[0]["detected"]
    summary = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert summary["errors"] == 2 and summary["configurations"]["broken"]["errors"] == 2


@pytest.mark.slow
def test_cli_serial_max_runs_then_resume(tmp_path, capsys):
    camp = tmp_path / "t.yaml"
    camp.write_text(TINY, encoding="utf-8")
    out = tmp_path / "o"
    assert main(["campaign", str(camp), "--out", str(out), "--serial", "--max-runs", "1",
                 "--no-figures"]) == 0
    text = capsys.readouterr().out
    assert "ran 1 runs" in text and "4 remaining" in text
    assert main(["campaign", str(camp), "--out", str(out), "--workers", "0", "--resume",
                 "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "1 already recorded, 0 remaining, 0 failed" in text
    assert "paper: detection 100.0%" in text and "false alarms 0 in 0.2 nominal h" in text
    assert (out / "figures" / "detection_paper.png").is_file()
    assert main(["campaign", str(camp), "--out", str(tmp_path / "w"), "--workers", "-1"]) == 2
    assert "--workers must be >= 0" in capsys.readouterr().err


def test_bounds():
    lo, hi = clopper_pearson(0, 5)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 5))
    lo, hi = clopper_pearson(5, 5)
    assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / 5))
    lo, hi = clopper_pearson(50, 100)
    assert (lo, hi) == pytest.approx((0.3983, 0.6017), abs=1e-4)
    assert poisson_upper(0, 100.0) == pytest.approx(2.9957 / 100.0, rel=1e-4)
    assert poisson_upper(0, 100.0) <= 0.03
    assert poisson_upper(3, 10.0) == pytest.approx(7.7537 / 10.0, rel=1e-4)
    assert clopper_pearson(0, 0) == (0.0, 1.0) and poisson_upper(0, 0.0) == math.inf


@pytest.mark.slow
def test_report_campaign_section(smoke_serial, tmp_path):
    from spacecraft_fdi.report.campaign_section import section_campaign
    from spacecraft_fdi.report.document import Document

    out, _ = smoke_serial
    doc = Document("t")
    figs, js = section_campaign(doc, out, tmp_path, "figures")
    md = doc.to_markdown()
    assert "## Monte Carlo campaign" in md and "Campaign **smoke**" in md
    assert "| paper | 0 in 0.2 h (2 seeds) |" in md
    assert "campaign_detection_paper.png" in figs and (tmp_path / figs[0]).is_file()
    assert js["summary"]["runs"] == len(load_campaign("smoke").runs)


def test_report_bad_campaign_dir_is_one_line(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    for d, match in ((tmp_path / "nope", "no such directory"),
                     (tmp_path / "empty", r"summary\.json: missing")):
        assert main(["report", "--out", str(tmp_path / "r"), "--cases", "none",
                     "--campaign", str(d)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1
        assert "report --campaign" in err[0] and match.replace("\\", "") in err[0]


@pytest.mark.slow
def test_progress_bar_only_on_a_terminal(tiny, tmp_path, capsys):
    run_campaign(tiny, tmp_path / "a", workers=0, max_runs=1, figures=False)
    assert "1/1" not in capsys.readouterr().err  # stderr is not a terminal here
    run_campaign(tiny, tmp_path / "b", workers=0, max_runs=1, progress=True, figures=False)
    err = capsys.readouterr().err
    assert "tiny: 100%" in err and "1/1" in err and "run/s" in err


@pytest.mark.slow
def test_existing_scheduler_gives_the_same_records(tiny, tiny_serial, tmp_path):
    import logging

    from distributed import LocalCluster

    serial = _first(tiny_serial, 2)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=logging.ERROR) as cluster:
        remote = run_campaign(tiny, tmp_path / "r", scheduler=cluster.scheduler_address,
                              max_runs=2, figures=False)
    assert remote.ran == 2 and comparable(remote.records) == comparable(serial)


# --- issue 23: infrastructure failures, no-worker timeout, records that always fit the table ---

def _killer(marker_dir, always, once, run, configurations, sim_config):
    """Run function of the cluster tests: kills its own worker process (SIGKILL) when the run's
    index is in ``always``, or in ``once`` on its first attempt (marker file); else the real
    run. Pickled by value (the workers do not import the test module)."""
    import os
    import signal
    from pathlib import Path

    from spacecraft_fdi.campaign.run import execute_run

    marker = Path(marker_dir) / f"run{run.index}"
    if run.index in always or (run.index in once and not marker.exists()):
        marker.write_text("killed")
        os.kill(os.getpid(), signal.SIGKILL)
    return execute_run(run, configurations, sim_config)


def _hang(run, configurations, sim_config):
    """A run that never ends (a Python loop: the timeout's exception gets in between sleeps)."""
    import time

    while True:
        time.sleep(0.02)


def _by_value():
    import sys

    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.mark.slow
def test_killed_worker_is_retried_then_an_infrastructure_failure_resume_reruns_it(
        tiny, tiny_serial, tmp_path):
    import functools

    import pyarrow.parquet as pq

    _by_value()
    serial = _first(tiny_serial, 3)
    out = tmp_path / "c"
    # run 0 kills its worker at every attempt; run 1 only at its first one
    fn = functools.partial(_killer, str(tmp_path), {0}, {1})
    got = run_campaign(tiny, out, workers=1, max_runs=3, retries=1, figures=False, run_fn=fn)
    assert (got.ran, got.infrastructure, got.retried) == (3, 1, 2)
    assert got.remaining == len(tiny.runs) - 2       # the lost run is still to do
    by = {r["index"]: r for r in got.records}
    lost = by[0]
    assert lost["failure"] == "infrastructure" and lost["attempts"] == 2
    assert lost["error"].startswith("KilledWorker") and "after 2 attempts" in lost["error"]
    assert lost["detected"] is None
    assert by[1]["error"] is None and by[1]["failure"] is None and by[1]["attempts"] == 2
    assert by[2]["attempts"] == 1
    assert comparable([by[1], by[2]]) == comparable(
        r for r in serial if r["index"] in (1, 2))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["infrastructure_failures"] == 1 and summary["complete"] is False
    assert pq.read_table(out / "runs.parquet").column("failure").to_pylist() == \
        ["infrastructure", None, None]
    # --resume runs the lost run again (and only it, with --max-runs 1)
    seen = []
    again = run_campaign(tiny, out, workers=0, resume=True, max_runs=1, figures=False,
                         on_records=seen.append)
    assert again.ran == 1 and [r[0]["index"] for r in seen] == [0]
    assert again.skipped == 2 and again.infrastructure == 0
    assert comparable(again.records) == comparable(serial)
    assert len(read_records(out)) == 4     # the infrastructure record stays in the log


def test_a_run_that_exceeds_the_timeout_is_an_infrastructure_failure(tiny, tmp_path):
    got = run_campaign(tiny, tmp_path / "o", workers=0, max_runs=1, retries=1,
                       run_timeout_s=0.3, figures=False, run_fn=_hang)
    (rec,) = got.records
    assert (got.infrastructure, got.retried) == (1, 1)
    assert rec["failure"] == "infrastructure" and rec["attempts"] == 2
    assert rec["error"].startswith("RunTimeout: the run took longer than 0.3 s")


@pytest.mark.slow
def test_timeout_on_a_worker(tiny, tmp_path):
    _by_value()
    got = run_campaign(tiny, tmp_path / "o", workers=1, max_runs=1, retries=0,
                       run_timeout_s=0.5, figures=False, run_fn=_hang)
    (rec,) = got.records
    assert rec["failure"] == "infrastructure" and rec["error"].startswith("RunTimeout")


@pytest.mark.slow
def test_a_cluster_without_workers_is_an_error_and_keeps_the_records(tiny, tmp_path, capsys):
    import logging
    import time

    from distributed import Client, LocalCluster

    out = tmp_path / "o"
    run_campaign(tiny, out, workers=0, max_runs=1, figures=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        cluster.scale(0)                               # every worker gone
        while client.nthreads():
            time.sleep(0.1)
        with pytest.raises(CampaignError, match=r"has had no worker for 1 s "
                           r"\(--no-worker-timeout\) with 4 runs pending.*--resume"):
            run_campaign(tiny, out, scheduler=cluster.scheduler_address, resume=True,
                         no_worker_timeout_s=1.0, figures=False)
        camp = tmp_path / "t.yaml"
        camp.write_text(TINY, encoding="utf-8")
        assert main(["campaign", str(camp), "--out", str(out), "--resume", "--scheduler",
                     cluster.scheduler_address, "--no-worker-timeout", "1"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "no worker for 1 s" in err[0]
    assert len(read_records(out)) == 1
    rest = run_campaign(tiny, out, workers=0, resume=True, figures=False)
    assert rest.skipped == 1 and rest.ran == len(tiny.runs) - 1


def _bad_field(run, configurations, sim_config):
    from spacecraft_fdi.campaign.run import execute_run

    recs = execute_run(run, configurations, sim_config)
    recs[0]["false_alarms"] = 2**70          # does not fit the int64 column
    return recs


@pytest.mark.slow
def test_a_record_that_does_not_fit_the_table_is_a_run_failure(tiny, tmp_path):
    import pyarrow.parquet as pq

    got = run_campaign(tiny, tmp_path / "o", workers=0, max_runs=1, figures=False,
                       run_fn=_bad_field)
    (rec,) = got.records
    assert rec["failure"] == "run" and rec["error"].startswith("RecordError: run ")
    assert "field 'false_alarms'" in rec["error"] and "int64" in rec["error"]
    assert pq.read_table(tmp_path / "o" / "runs.parquet").num_rows == 1


def test_a_failed_final_write_is_one_line_and_keeps_the_records(tiny, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "runs.parquet.tmp").mkdir()           # the table cannot be written
    with pytest.raises(CampaignError, match=r"cannot write the tables: .*the 1 records are "
                       r"kept in records\.jsonl \(--resume writes them again\)") as info:
        run_campaign(tiny, out, workers=0, max_runs=1, figures=False)
    assert "\n" not in str(info.value)
    assert len(read_records(out)) == 1
    (out / "runs.parquet.tmp").rmdir()
    again = run_campaign(tiny, out, workers=0, resume=True, max_runs=0, figures=False)
    assert again.ran == 0 and len(again.records) == 1 and (out / "runs.parquet").is_file()


def test_bad_engine_options(tiny, tmp_path):
    for kw, match in (({"retries": -1}, "--retries must be an integer"),
                      ({"run_timeout_s": 0.0}, "--run-timeout must be"),
                      ({"no_worker_timeout_s": float("inf")}, "--no-worker-timeout must be")):
        with pytest.raises(CampaignError, match=match):
            run_campaign(tiny, tmp_path / "o", workers=0, **kw)
