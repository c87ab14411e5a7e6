# SPDX-License-Identifier: Apache-2.0
"""Progress on stderr for every long command (issue 25 item 6; spacecraft_fdi/progress.py):
off a terminal, lines with the expected wording; ``--quiet`` none; stdout the same with and
without; errors still one line. And the campaign's install hint per install kind (item 7).

Tiny inputs (one 30 s simulated bag); ``SPACECRAFT_FDI_PROGRESS_INTERVAL=0`` makes every step
a line. The commands run through :func:`spacecraft_fdi.cli.main` in this process (stderr is
pytest's capture, not a terminal).
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import pytest

from spacecraft_fdi import progress
from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import CampaignError, OptionError

TIMING = re.compile(r"\d+\.\d+ s")


@pytest.fixture(autouse=True)
def _every_step(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(progress.INTERVAL_ENV, "0")


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("bag") / "case1.mcap"
    assert main(["simulate", "--scenario", "case1", "--duration", "30", "--out", str(path),
                 "--quiet"]) == 0
    return path


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[str, str]:
    capsys.readouterr()
    assert main(list(argv)) == 0
    out, err = capsys.readouterr()
    return TIMING.sub("T s", out), err


def _compare(capsys: pytest.CaptureFixture[str], argv: list[str], wording: list[str]) -> str:
    """Run ``argv`` with and without ``--quiet``: progress lines with ``wording`` (each a
    regular expression) on stderr, none with --quiet, the same stdout (timings masked)."""
    out, err = _run(capsys, *argv)
    for w in wording:
        assert re.search(w, err, flags=re.M), (w, err)
    q_out, q_err = _run(capsys, *argv, "--quiet")
    assert q_out == out
    for w in wording:
        assert not re.search(w, q_err, flags=re.M), (w, q_err)
    return err


def test_simulate(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    err = _compare(capsys, ["simulate", "--scenario", "case1", "--duration", "30", "--out",
                            str(tmp_path / "s.mcap")],
                   [r"^simulate: 0 of 30 s simulated, ", r"^simulate: 10 of 30 s simulated, ",
                    r"^simulate: 30 of 30 s simulated done in "])
    assert "\r" not in err


def test_simulate_model_driven(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from spacecraft_fdi.resources import config_path

    _compare(capsys, ["simulate", "--model", str(config_path("models", "skewed_gyros.yaml")),
                      "--scenario", "nominal", "--duration", "30",
                      "--out", str(tmp_path / "m.mcap")],
             [r"^simulate: 0 of 30 s simulated", r"^simulate: 30 of 30 s simulated done in "])


def test_replay(capsys: pytest.CaptureFixture[str], bag: Path) -> None:
    err = _compare(capsys, ["replay", str(bag)],
                   [r"^replay: 0 of 30 s message time, ", r"^replay: \d+ of 30 s message time, "
                    r"[\d.]+ s elapsed, ETA \d+ s$", r"^replay: 30 of 30 s message time done in "])
    assert len(re.findall(r"^replay: ", err, flags=re.M)) >= 5


def test_replay_json_stdout_unchanged(capsys: pytest.CaptureFixture[str], bag: Path) -> None:
    import json

    out, _err = _run(capsys, "replay", str(bag), "--json", "-", "--engine", "batch")
    q_out, _ = _run(capsys, "replay", str(bag), "--json", "-", "--engine", "batch", "--quiet")
    a, b = json.loads(out), json.loads(q_out)
    a.pop("timing"), b.pop("timing")
    assert a == b


def test_replay_error_is_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    capsys.readouterr()
    assert main(["replay", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("spacecraft-fdi replay: error: "), err


@pytest.mark.slow
def test_calibrate(capsys: pytest.CaptureFixture[str], bag: Path, tmp_path: Path) -> None:
    _compare(capsys, ["calibrate", str(bag), "--simulate", "nominal", "--seeds", "1",
                      "--duration", "20", "--out", str(tmp_path / "t.yaml")],
             [rf"^calibrate: {re.escape(str(bag))} \(1 of 2\), ",
              r"^calibrate: simulated nominal seed 1 20 s \(2 of 2\), [\d.]+ s elapsed",
              r"^calibrate: 2 of 2 done in "])


@pytest.mark.slow
def test_campaign(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    pytest.importorskip("distributed", reason="the campaign extra is not installed")
    spec = tmp_path / "tiny.yaml"
    spec.write_text("name: tiny\nduration: 20.0\nonset: 5.0\nseeds: [1]\n"
                    "configurations:\n  - {name: paper, arrs: paper}\n"
                    "faults:\n  - {targets: [uv_y], type: bias, sizes: {large: 5.0e-3}}\n"
                    "nominal: {count: 1, duration: 20.0, first_seed: 1000}\n")
    wording = [r"^campaign tiny: 0 of 2 runs, ", r"^campaign tiny: 1 of 2 runs, [\d.]+ s elapsed",
               r"^campaign tiny: 2 of 2 runs done in "]
    base = ["campaign", str(spec), "--serial", "--no-figures"]
    out, err = _run(capsys, *base, "--out", str(tmp_path / "a"))
    for w in wording:
        assert re.search(w, err, flags=re.M), (w, err)
    for flag, d in (("--quiet", "b"), ("--no-progress", "c")):   # the old name, an alias
        q_out, q_err = _run(capsys, *base, "--out", str(tmp_path / d), flag)
        assert q_out.replace(f"{tmp_path}/{d}", "DIR") == out.replace(f"{tmp_path}/a", "DIR")
        assert "campaign tiny:" not in q_err


@pytest.mark.slow
def test_report_sections_and_cases(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """Which section the report is on, and within the fault cases which case (the sections
    themselves are stubbed: the real report takes minutes; test_report_* build it)."""
    from spacecraft_fdi.report import build as B

    monkeypatch.setattr(B, "_analyses_and_labels", lambda *a: None)  # skip the analysis
    from spacecraft_fdi.report import analysis_section, sensors_section

    monkeypatch.setattr(analysis_section, "section_model", lambda *a, **k: [])
    monkeypatch.setattr(sensors_section, "section_sensors", lambda *a, **k: {})

    def cases(doc, model, case_list, duration, seed, figures, data, workers):
        with progress.task("fault cases", len(case_list)) as step:
            for i, c in enumerate(case_list):
                step(i, c)
        return []

    monkeypatch.setattr(B, "_cases", cases)
    err = _compare(capsys, ["report", "--out", str(tmp_path / "r"), "--cases", "case1,case2",
                            "--no-full-graph"],
                   [r"^report: Model and weighted digraph \(1 of 8\), ",
                    r"^report: Sensor placement \(7 of 8\), ", r"^report: Fault cases \(8 of 8\)",
                    r"^fault cases: case2 \(2 of 2\), ", r"^report: 8 of 8 done in "])
    assert "ARR selection (6 of 8)" in err


def test_progress_lines_and_quiet() -> None:
    buf = io.StringIO()
    with progress.Progress(buf, interval_s=0.0).task("job", 4, unit="runs") as step:
        for k in range(1, 5):
            step(k, "")
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith("job: 0 of 4 runs, ") and "ETA" not in lines[0]
    assert re.fullmatch(r"job: 2 of 4 runs, [\d.]+ s elapsed, ETA \d+ s", lines[2])
    assert lines[-1].startswith("job: 4 of 4 runs done in ")
    quiet = io.StringIO()
    with progress.Progress(quiet, enabled=False).task("job", 4) as step:
        step(0, "a")
    assert quiet.getvalue() == ""


def test_interval_throttles_lines() -> None:
    buf = io.StringIO()
    with progress.Progress(buf, interval_s=3600.0).task("job", 10 ** 5) as step:
        for k in range(10 ** 5):
            step(k, "x")
    # off a terminal a task shorter than the interval says nothing at all
    assert buf.getvalue() == ""
    buf = io.StringIO()
    with progress.Progress(buf, interval_s=0.0).task("job", 3) as step:
        for k in range(3):
            step(k, "x")
    assert len(buf.getvalue().splitlines()) == 4      # every step, then the end


def test_a_failing_task_has_no_done_line() -> None:
    buf = io.StringIO()
    with pytest.raises(ValueError), progress.Progress(buf, interval_s=0.0).task("job", 3) as step:
        step(0, "a")
        raise ValueError("bad")
    assert buf.getvalue().endswith("\n") and "done" not in buf.getvalue()


def test_no_command_progress_is_a_noop(capsys: pytest.CaptureFixture[str]) -> None:
    with progress.task("library", 3) as step:      # no progress.using(): library callers
        step(0, "a")
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("value", ["-1", "soon", "nan"])
def test_bad_interval_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, value: str) -> None:
    monkeypatch.setenv(progress.INTERVAL_ENV, value)
    with pytest.raises(OptionError, match=f"{progress.INTERVAL_ENV} must be a number of seconds"):
        progress.default_interval()


def test_bad_interval_from_the_command_line(monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str],
                                            tmp_path: Path) -> None:
    monkeypatch.setenv(progress.INTERVAL_ENV, "-1")
    capsys.readouterr()
    assert main(["simulate", "--scenario", "case1", "--duration", "5", "--out",
                 str(tmp_path / "x.mcap")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "SPACECRAFT_FDI_PROGRESS_INTERVAL must be" in err


def test_campaign_hint_per_install_kind(monkeypatch: pytest.MonkeyPatch) -> None:
    from spacecraft_fdi import resources
    from spacecraft_fdi.campaign import engine

    monkeypatch.setattr(resources, "install_kind", lambda: "pip")
    with pytest.raises(CampaignError, match=r"'no_such_module_xyz' is not installed: pip "
                       r"install 'spacecraft_fdi\[campaign\]'"):
        engine.need("no_such_module_xyz")
    monkeypatch.setattr(resources, "install_kind", lambda: "ros")
    with pytest.raises(CampaignError) as info:
        engine.need("no_such_module_xyz")
    msg = str(info.value)
    assert "pip install 'dask[distributed]' pyarrow tqdm" in msg
    assert "--system-site-packages" in msg and "PEP 668" in msg
    assert "spacecraft_fdi[campaign]" not in msg and "\n" not in msg


def test_install_kind_here_is_pip() -> None:
    from spacecraft_fdi.resources import install_kind

    assert install_kind() == "pip"      # a checkout (the tests run from the source tree)
