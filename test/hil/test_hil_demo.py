# SPDX-License-Identifier: Apache-2.0
"""The README demo (``python -m spacecraft_fdi.demo``) end to end, on the short case3 run."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # processes over DDS


def test_demo_short_case3(tmp_path, ros_env):
    out = tmp_path / "demo_out"
    proc = subprocess.run([sys.executable, "-m", "spacecraft_fdi.demo", "--short", "--rtf",
                           "20", "--out-dir", str(out), "--no-report"], env=ros_env,
                          capture_output=True, text=True, timeout=180, check=False)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    text = proc.stdout
    # The packaged selection (all 8 paper ARRs): gyro 1 saturation moves ARR4-ARR7.
    assert "fired residuals : ARR4, ARR5, ARR6, ARR7" in text
    assert "candidate       : [f1, f3]  supported by ARR4, ARR5, ARR6, ARR7" in text
    assert "offline analysis of deep_space_probe" in text
    assert "detection delay" in text and "-> same as live" in text
    assert "open it in Foxglove" in text
    assert (out / "fdi_log.mcap").is_file()


def test_demo_bad_case_is_refused(tmp_path, ros_env):
    proc = subprocess.run([sys.executable, "-m", "spacecraft_fdi.demo", "--case", "case9",
                           "--out-dir", str(tmp_path / "d")], env=ros_env,
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 1
    assert "spacecraft_fdi demo: error: no scenario 'case9'" in proc.stderr
    assert "Traceback" not in proc.stderr
