# SPDX-License-Identifier: Apache-2.0
"""``replay --out RESULTS.mcap``: FDI outputs as the live node publishes them, into an MCAP.

The same :class:`~spacecraft_fdi.ros.outputs.OutputBuilder` as ``fdi_node`` builds the messages,
so a results file holds ``/fdi/residuals``, ``/fdi/states``, ``/fdi/flags``, ``/fdi/isolation``,
``/fdi/thresholds``, ``/diagnostics`` and ``/fdi/reconstructed/<stream>`` (accommodation,
``ros/reconstructed.py``) with the node's content (the node adds its own
``fdi_node: node`` status to ``/diagnostics``). Log time = the tick stamp. The topic names are
the node's, resolved in the root namespace (``OutputTopics().absolute()``), and the status
names carry the default node name (``fdi_node: components/gyro1``), so a results file and the
log of an ``fdi_node`` started without namespace or rename line up in Foxglove.

Example (what ``spacecraft-fdi replay BAG --out RESULTS.mcap`` does)::

    with ResultsWriter.for_config("results.mcap", config) as writer:
        result = replay_bag(bag, config=config, callback=writer.write)
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from spacecraft_fdi.contract import FdiConfig, FdiOutput
from spacecraft_fdi.ros.outputs import (
    ACTIONS_KEY,
    ACTIONS_TOPIC,
    DIAG_PREFIX,
    OUTPUT_TYPES,
    OutputBuilder,
    OutputTopics,
)

if TYPE_CHECKING:
    from spacecraft_fdi.fdi.pipeline import Pipeline


class ResultsWriter:
    """Incremental results MCAP (for replays that stream outputs).

    Args:
        path: output file.
        pipeline: what produces the outputs (:func:`~spacecraft_fdi.fdi.pipeline.build_pipeline`,
            or ``FdiCore.pipeline``): residual ids, signature, thresholds, interface.
        diagnostics_period_s: as the node parameter of that name.
        topics: output topic names (absolute; default: the node's, in the root namespace).
        prefix: status-name prefix of ``/diagnostics`` (default the node's ``fdi_node``).

    Raises:
        BagError: the file cannot be written.
    """

    def __init__(self, path: str | Path, *, pipeline: Pipeline, diagnostics_period_s: float = 1.0,
                 topics: OutputTopics | None = None, compression: str = "zstd",
                 prefix: str = DIAG_PREFIX) -> None:
        from spacecraft_fdi.bag import BagWriter, msgtype_of, sensor_qos_yaml

        self.topics = (topics or OutputTopics()).absolute()
        self.builder = OutputBuilder(pipeline.residual_ids, dict(pipeline.signature),
                                     interface=pipeline.interface,
                                     diagnostics_period_s=diagnostics_period_s, prefix=prefix)
        self._thresholds = tuple(float(t) for t in pipeline.thresholds)
        self._bag = BagWriter(path, compression=compression)
        for key, topic in self.topics.items():
            # as fdi_node offers them: thresholds latched (transient local, depth 1)
            qos = sensor_qos_yaml(reliable=True, depth=1 if key == "thresholds" else 10,
                                  transient_local=key == "thresholds")
            self._bag.add_topic(topic, msgtype_of(OUTPUT_TYPES[key]), qos=qos)
        # accommodation: fdi/reconstructed/<stream> in the stream's own type (as fdi_node)
        from spacecraft_fdi.bag.convert import codecs
        from spacecraft_fdi.fdi.accommodation import sensor_streams
        from spacecraft_fdi.ros.reconstructed import reconstructed_topic

        all_codecs = codecs(pipeline.interface)
        self._codecs = {s: all_codecs[s] for s in sensor_streams(pipeline)}
        self.reconstructed_topics = {s: "/" + reconstructed_topic(s) for s in self._codecs}
        for s, topic in self.reconstructed_topics.items():
            self._bag.add_topic(topic, self._codecs[s].msgtype,
                                qos=sensor_qos_yaml(reliable=True, depth=10))
        # recovery actions (recovery/engine.py), as fdi_node publishes them on fdi/actions:
        # the topic is added with the first action
        self.actions_topic = "/" + ACTIONS_TOPIC
        self._actions_added = False
        self.count = 0
        self._started = False

    @classmethod
    def for_config(cls, path: str | Path, config: FdiConfig, *,
                   diagnostics_period_s: float = 1.0) -> ResultsWriter:
        """Writer for the outputs of ``FdiCore(config)`` (builds the cached pipeline)."""
        from spacecraft_fdi.fdi.pipeline import build_pipeline

        return cls(path, pipeline=build_pipeline(config),
                   diagnostics_period_s=diagnostics_period_s)

    def write(self, out: FdiOutput) -> None:
        """Write the messages of one :class:`FdiOutput`."""
        ns = round(out.stamp_s * 1e9)
        if not self._started:
            self._started = True
            self._bag.write(self.topics.thresholds, self.builder.thresholds_msg(self._thresholds),
                            ns)
        for key, msg in self.builder.build(out):
            self._bag.write(getattr(self.topics, key), msg, ns)
            self.count += 1
        if out.reconstructed:
            from spacecraft_fdi.ros.reconstructed import reconstructed_messages

            for stream, msg in reconstructed_messages(out, self._codecs):
                self._bag.write(self.reconstructed_topics[stream], msg, ns)
                self.count += 1

    def write_action(self, action: Any) -> None:
        """Write one fired recovery action (``fdi/actions``), at its tick's stamp."""
        from std_msgs.msg import String

        if not self._actions_added:
            from spacecraft_fdi.bag import msgtype_of, sensor_qos_yaml

            self._bag.add_topic(self.actions_topic, msgtype_of(OUTPUT_TYPES[ACTIONS_KEY]),
                                qos=sensor_qos_yaml(reliable=True, depth=10))
            self._actions_added = True
        self._bag.write(self.actions_topic, String(data=action.to_text()),
                        round(action.stamp_s * 1e9))
        self.count += 1

    def close(self) -> None:
        """Finalize the file."""
        self._bag.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

