# SPDX-License-Identifier: Apache-2.0
"""The collector setting of the package's own processes (spacecraft_fdi/gcpolicy.py): what
:func:`apply` sets and what it leaves, the entry points that apply it, and the one-line error
of a bad ``SPACECRAFT_FDI_GC`` at each of them."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from spacecraft_fdi import gcpolicy
from spacecraft_fdi.errors import OptionError

DEFAULT = (700, 10, 10)  # CPython's own thresholds


@pytest.fixture(autouse=True)
def _thresholds(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Each test starts from CPython's setting, the collector on, no variable set; the suite's
    setting and the collector on afterwards (the suite always runs it on: reading whether it
    is on could catch a library thread's moment of turning it off)."""
    before = gc.get_threshold()
    monkeypatch.delenv(gcpolicy.ENV_VAR, raising=False)
    gc.set_threshold(*DEFAULT)
    gc.enable()
    yield
    gc.set_threshold(*before)
    gc.enable()


def test_apply_raises_the_young_threshold_only() -> None:
    gc.set_threshold(700, 7, 3)
    gcpolicy.apply()
    assert gc.get_threshold() == (gcpolicy.YOUNG_THRESHOLD, 7, 3)
    gcpolicy.apply()  # idempotent
    assert gc.get_threshold() == (gcpolicy.YOUNG_THRESHOLD, 7, 3)


@pytest.mark.parametrize("value", ["tuned", " Tuned ", ""])
def test_tuned_is_the_default(monkeypatch: pytest.MonkeyPatch, value: str) -> None:
    monkeypatch.setenv(gcpolicy.ENV_VAR, value)
    gcpolicy.apply()
    assert gc.get_threshold()[0] == gcpolicy.YOUNG_THRESHOLD


def test_default_leaves_the_interpreters_setting(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(gcpolicy.ENV_VAR, "default")
    gcpolicy.apply()
    assert gc.get_threshold() == DEFAULT


@pytest.mark.parametrize("host", [(50_000, 10, 10), (0, 10, 10)])
def test_a_hosts_higher_threshold_or_threshold_0_is_kept(host: tuple[int, int, int]) -> None:
    gc.set_threshold(*host)
    gcpolicy.apply()
    assert gc.get_threshold() == host


def test_a_disabled_collector_stays_off(monkeypatch: pytest.MonkeyPatch) -> None:
    """Only the threshold is set (for when the host turns it on): whether the collector is on
    at the instant of the call is not looked at, a library thread may have turned it off for a
    moment (dask does; the doctest once failed on a suite worker that way). ``apply`` never
    turns it on (checked by refusing the call, not by reading the state another thread may
    change)."""
    def refuse() -> None:
        raise AssertionError("apply() turned the collector on")

    real_enable = gc.enable
    monkeypatch.setattr(gc, "enable", refuse)
    gc.disable()
    gcpolicy.apply()
    monkeypatch.setattr(gc, "enable", real_enable)   # the fixture turns it on again
    assert gc.get_threshold()[0] == gcpolicy.YOUNG_THRESHOLD


@pytest.mark.parametrize("value", ["off", "1", "fast"])
def test_a_bad_value_names_the_variable(monkeypatch: pytest.MonkeyPatch, value: str) -> None:
    monkeypatch.setenv(gcpolicy.ENV_VAR, value)
    with pytest.raises(OptionError, match=rf"SPACECRAFT_FDI_GC must be one of tuned, default, "
                                          rf"got '{value}'"):
        gcpolicy.apply()
    assert gc.get_threshold() == DEFAULT


def test_importing_the_package_changes_nothing() -> None:
    code = ("import gc; gc.set_threshold(700, 10, 10)\n"
            "import spacecraft_fdi.fdi, spacecraft_fdi.cli, spacecraft_fdi.campaign.engine\n"
            "print(gc.get_threshold())")
    env = {k: v for k, v in os.environ.items() if k != gcpolicy.ENV_VAR}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert out.strip() == "(700, 10, 10)"


def test_the_command_line_applies_it(tmp_path: Path) -> None:
    from spacecraft_fdi.cli import main

    assert main(["analyze", "--json", str(tmp_path / "a.json")]) == 0
    assert gc.get_threshold()[0] == gcpolicy.YOUNG_THRESHOLD


def test_a_campaign_task_leaves_the_workers_collector() -> None:
    """A task may run on a cluster the package does not own (``--scheduler``): its workers
    keep their setting."""
    from spacecraft_fdi.campaign.engine import attempt_batch

    assert attempt_batch(lambda run, configurations, sim: [], [object()], [], None, None,
                         False) == [([], None)]  # type: ignore[list-item]
    assert gc.get_threshold() == DEFAULT


def test_bad_value_from_the_command_line(monkeypatch: pytest.MonkeyPatch,
                                         capsys: pytest.CaptureFixture[str],
                                         tmp_path: Path) -> None:
    from spacecraft_fdi.cli import main

    monkeypatch.setenv(gcpolicy.ENV_VAR, "off")
    capsys.readouterr()
    assert main(["analyze", "--json", str(tmp_path / "a.json")]) == 2
    err = capsys.readouterr().err
    assert err == ("spacecraft-fdi analyze: error: SPACECRAFT_FDI_GC must be one of tuned, "
                   "default, got 'off'\n")
    assert not (tmp_path / "a.json").exists()


def test_bad_value_for_the_demo(monkeypatch: pytest.MonkeyPatch,
                                capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from spacecraft_fdi.demo import main

    monkeypatch.setenv(gcpolicy.ENV_VAR, "off")
    assert main(["--out-dir", str(tmp_path / "demo")]) == 2
    err = capsys.readouterr().err
    assert err == "spacecraft_fdi demo: error: SPACECRAFT_FDI_GC must be one of tuned, " \
                  "default, got 'off'\n"
    assert not (tmp_path / "demo").exists()


@pytest.mark.ros
@pytest.mark.parametrize("node", ["fdi_node", "sim_node"])
def test_bad_value_for_a_node(node: str, ros_env: dict[str, str]) -> None:
    pytest.importorskip("rclpy")
    env = {**ros_env, gcpolicy.ENV_VAR: "off"}
    proc = subprocess.run([sys.executable, "-m", f"spacecraft_fdi.ros.{node}"], env=env,
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr == (f"{node}: error: SPACECRAFT_FDI_GC must be one of tuned, default, "
                           f"got 'off'\n")
