# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi simulate``."""

from __future__ import annotations

from spacecraft_fdi.bag import bag_topics
from spacecraft_fdi.cli import main


def test_simulate_writes_the_bag(tmp_path, capsys):
    out = tmp_path / "c2.mcap"
    assert main(["simulate", "--scenario", "case2", "--duration", "4", "--seed", "3",
                 "--out", str(out)]) == 0
    topics = bag_topics(out)
    assert topics["/gyro"] == ("sensor_msgs/msg/Imu", 40)
    assert topics["/truth/attitude"] == ("geometry_msgs/msg/Vector3Stamped", 40)
    assert "scenario case2 seed 3, 4 s simulated" in capsys.readouterr().out
    assert main(["simulate", "--scenario", "nominal", "--duration", "1", "--no-truth",
                 "--out", str(out)]) == 0
    assert set(bag_topics(out)) == {"/gyro", "/uv_sensor", "/wheels", "/torque_cmd"}


def test_simulate_bad_input_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration: 5\nfaults: [{target: gyro1, type: bias, start: 1}]\n")
    assert main(["simulate", "--scenario", str(bad), "--out", str(tmp_path / "x.mcap")]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml: faults[0]: missing field 'magnitude'" in err
    assert main(["simulate", "--scenario", "nominal", "--duration", "-1",
                 "--out", str(tmp_path / "x.mcap")]) == 2
