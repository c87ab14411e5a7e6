# SPDX-License-Identifier: Apache-2.0
"""Two fdi_nodes in different namespaces: relative outputs, remapping, ``/**`` params files and
distinct diagnostics names (separate processes over real DDS)."""

from __future__ import annotations

import json
import signal

import pytest
from hil_tools import Listener, NodeProcess, kill_quietly

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # processes over DDS

VALUES = {"gyro": (0.0, 0.0, 0.0), "uv_sensor": (0.0, 0.0), "wheels": (0.0, 0.0, 0.0),
          "torque_cmd": (0.0, 0.0, 0.0)}


def test_two_namespaced_nodes(tmp_path, ros_env):
    from std_msgs.msg import String

    from spacecraft_fdi.ros.convert import sample_to_msg, stream_classes
    from spacecraft_fdi.ros.qos import sensor_qos

    params = tmp_path / "fdi_params.yaml"          # keyed "/**": applies in any namespace
    params.write_text("/**:\n  ros__parameters:\n    qos_depth: 6000\n"
                      "    diagnostics_period_s: 0.0\n    input_timeout_s: 5.0\n"
                      "    qos_reliability: reliable\n")
    common = ["--params-file", str(params)]
    sc1 = NodeProcess("spacecraft_fdi.ros.fdi_node", [*common, "-r", "__ns:=/sc1"],
                      env=ros_env, log=tmp_path / "sc1.log")
    sc2 = NodeProcess("spacecraft_fdi.ros.fdi_node", [
        *common, "-r", "__ns:=/sc2", "-r", "fdi/flags:=alarms", "-p", "topics.gyro:=gyro"],
        env=ros_env, log=tmp_path / "sc2.log")
    listener = Listener("test_ns_listener", ns="/sc1", prefix="sc1/fdi_node")
    try:
        iso2: list = []
        listener.subs.append(listener.node.create_subscription(
            String, "/sc2/fdi/isolation", lambda m: iso2.append(json.loads(m.data)), 1000))
        qos = sensor_qos(reliable=True, depth=100)
        classes = stream_classes()
        pubs = {s: listener.node.create_publisher(c, f"/{s}", qos) for s, c in classes.items()}
        pubs["sc2_gyro"] = listener.node.create_publisher(classes["gyro"], "/sc2/gyro", qos)

        def fdi_subs(topic: str, ns: str) -> int:
            return sum(1 for i in listener.node.get_subscriptions_info_by_topic(topic)
                       if i.node_name == "fdi_node" and i.node_namespace == ns)

        # inputs: absolute defaults are shared, the relative topics.gyro resolves in /sc2
        listener.spin_until(lambda: fdi_subs("/gyro", "/sc1") == 1
                            and fdi_subs("/sc2/gyro", "/sc2") == 1
                            and fdi_subs("/torque_cmd", "/sc2") == 1
                            and listener.subs[-1].get_publisher_count() == 1
                            and listener.subs[0].get_publisher_count() == 1
                            and all(p.get_subscription_count() >= 1 for p in pubs.values()),
                            90,
                            "both nodes' subscriptions and publishers")
        assert fdi_subs("/gyro", "/sc2") == 0
        # outputs are relative: in each namespace; remapped fdi/flags -> /sc2/alarms
        count = listener.node.count_publishers
        assert count("/sc1/fdi/flags") == 1 and count("/sc2/alarms") == 1
        assert count("/sc2/fdi/flags") == 0 and count("/fdi/flags") == 0
        assert count("/diagnostics") == 2                 # absolute, shared by both

        for k in range(40):
            for stream, vals in VALUES.items():
                msg = sample_to_msg(stream, k * 0.1, vals)
                pubs[stream].publish(msg)
                if stream == "gyro":
                    pubs["sc2_gyro"].publish(msg)
            listener.spin(0.005)
        listener.spin_until(lambda: any(r["stamp"] >= 3.0 for r in listener.isolation)
                            and any(r["stamp"] >= 3.0 for r in iso2), 60,
                            "outputs of both nodes")
        # the /** params file applied under both namespaces (qos_depth is in the node status;
        # diagnostics_period_s 0: a DiagnosticArray per tick)
        for prefix in ("sc1/fdi_node", "sc2/fdi_node"):
            found = listener.statuses(f"{prefix}: node")
            assert {kv.key: kv.value for kv in found[-1].values}["qos_depth"] == "6000"
            assert len(found) >= 10            # vs ~3 at the default 1 s period

        # diagnostics: "<node>: <path>", distinct per namespace, same paths
        names = {s.name for arr in listener.diagnostics for s in arr.status}
        one = {n.removeprefix("sc1/fdi_node: ") for n in names if n.startswith("sc1/fdi_node: ")}
        two = {n.removeprefix("sc2/fdi_node: ") for n in names if n.startswith("sc2/fdi_node: ")}
        assert one == two and "components/gyro1" in one and "node" in one
        assert {"isolation", "streams/gyro", "residuals/ARR1"} <= one
        assert len(names) == 2 * len(one)                 # nothing else, nothing shared
        status = {s.name: s for arr in listener.diagnostics for s in arr.status}
        assert status["sc1/fdi_node: components/gyro1"].hardware_id == "gyro1"
        assert status["sc1/fdi_node: streams/gyro"].hardware_id == "/gyro"
        assert status["sc2/fdi_node: streams/gyro"].hardware_id == "/sc2/gyro"
        assert status["sc2/fdi_node: residuals/ARR1"].hardware_id == ""
        keys = {kv.key for kv in status["sc1/fdi_node: residuals/ARR1"].values}
        assert {"value", "threshold", "faults"} <= keys
        listener.spin_until(lambda: listener.node_counters().get("received.gyro") == "40", 30,
                            "sc1/fdi_node to report all 40 gyro samples (reliable QoS)")
        assert sc1.stop(signal.SIGINT) == 0, sc1.text()[-3000:]
        assert sc2.stop(signal.SIGINT) == 0, sc2.text()[-3000:]
    finally:
        kill_quietly(sc1, sc2)
        listener.close()
