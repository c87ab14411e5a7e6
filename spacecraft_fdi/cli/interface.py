# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi interface``: check a model's interface file, show its streams and components,
and write the fdi_node params file that goes with it (docs/interface-format.md).

A params file written for one model does not fit another: its ``topics.<stream>`` names the
first model's streams, and fdi_node refuses unknown parameters. ``--params-file OUT`` writes
every fdi_node parameter with its default, the model and interface paths and this interface's
``topics.<stream>`` entries, ready for ``--ros-args --params-file OUT``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from spacecraft_fdi.cli._io import check_output, write_json


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``interface`` subcommand."""
    p = subparsers.add_parser(
        "interface",
        help="check an interface file against its model and print its streams",
        description="Load a model and its interface file (by default the one beside the model: "
        "X/interfaces/NAME.yaml for X/models/NAME.yaml), check them together, and print the "
        "stream table (topic, message type, field path, unit, range per signal) and the "
        "components. Exit 2 with one line naming the file, stream and field on any misfit.",
    )
    p.add_argument("model", nargs="?", default=None, metavar="MODEL",
                   help="model file (default: the packaged model)")
    p.add_argument("--interface", default=None, metavar="FILE",
                   help="interface file (default: the one beside the model)")
    p.add_argument("--json", default=None, metavar="FILE",
                   help="write the streams and components as JSON ('-' for stdout)")
    p.add_argument("--params-file", default=None, metavar="OUT",
                   help="write an fdi_node params file for this model and interface")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Check, print, optionally write the params file; return 0."""
    from spacecraft_fdi.interface import interface_path_for, load_interface
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.resources import packaged_model_path

    check_output(args.json, "--json")
    check_output(args.params_file, "--params-file")
    model_path = Path(args.model) if args.model else packaged_model_path()
    model = load_model(model_path)
    path = Path(args.interface) if args.interface else interface_path_for(model_path)
    iface = load_interface(path, model=model)
    doc = {
        "interface": iface.name, "file": str(path), "model": model.name,
        "streams": [{"name": s.name, "topic": s.topic, "type": s.msgtype, "rate_hz": s.rate_hz,
                     "stamp": str(s.stamp),
                     "fields": [{"signal": c.signal, "path": c.path.text, "unit": c.unit,
                                 "range": list(c.range) if c.range else None,
                                 "monitor": dict(c.monitor)} for c in s.channels]}
                    for s in iface.streams],
        "components": [{"name": c.name, "fault": c.fault, "signal": c.signal,
                        "hardware_id": c.hardware_id, "fault_types": list(c.fault_types)}
                       for c in iface.components],
    }
    out = sys.stderr if args.json == "-" else sys.stdout
    out.write(f"interface {iface.name} ({path}) fits model {model.name}: "
              f"{len(iface.streams)} streams, {len(iface.components)} components\n")
    for s in iface.streams:
        rate = f", {s.rate_hz:g} Hz" if s.rate_hz else ""
        out.write(f"  {s.name:<14} {s.topic:<18} {s.msgtype} (stamp {s.stamp}{rate})\n")
        for c in s.channels:
            rng = f"  range [{c.range[0]:g}, {c.range[1]:g}]" if c.range else ""
            out.write(f"      {c.signal:<10} {c.path.text:<24} {c.unit}{rng}\n")
    for c in iface.components:
        out.write(f"  component {c.name:<10} fault {c.fault:<10} signal {c.signal}\n")
    if args.json:
        write_json(args.json, doc)
    if args.params_file:
        from spacecraft_fdi.ros.params import node_params, params_file_text

        values = {"model": str(model_path.resolve()), "interface": str(path.resolve())}
        text = params_file_text(values, specs=node_params(iface))
        header = (f"# fdi_node parameters for model {model.name}, interface {iface.name}\n"
                  f"# written by: spacecraft-fdi interface {model_path} --params-file "
                  f"{args.params_file}\n")
        target = Path(args.params_file)
        try:
            target.write_text(header + text, encoding="utf-8")
        except OSError as exc:
            from spacecraft_fdi.errors import ConfigError

            raise ConfigError(f"{target}: cannot write the params file: "
                              f"{exc.strerror or exc}") from None
        out.write(f"wrote {target}\n")
    return 0
