# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi sensors``: minimal sets of extra measurements for full diagnosability.

Example:
    spacecraft-fdi sensors                          # packaged model, system level, mixed
    spacecraft-fdi sensors --causality int --json sensors.json
    spacecraft-fdi sensors my_model.yaml --require detectability --max-size 2 --json -
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, TextIO

from spacecraft_fdi.cli._io import check_output, write_json
from spacecraft_fdi.cli._types import int_in

CAUSALITIES = ("der", "int", "mixed")


def register(subparsers: Any) -> None:
    """Add the ``sensors`` subcommand."""
    p = subparsers.add_parser(
        "sensors",
        help="sensor placement: minimal sets of extra measurements (unknowns to measure)",
        description="Find the inclusion-minimal sets of additional measurements, chosen among "
        "the model's unknown signals, that make every fault detectable and every ordered pair "
        "of faults isolable (as far as measuring every unknown would), under a causality. "
        "Smallest sets first; an empty set means no extra sensor is needed.",
    )
    p.add_argument("model", nargs="?", metavar="MODEL", help="model YAML file (default: packaged)")
    p.add_argument("--level", metavar="NAME", default=None,
                   help="diagnosis level (default: the model's default_level; 'full' = every "
                   "equation)")
    p.add_argument("--causality", choices=CAUSALITIES, default="mixed",
                   help="residual causality (default: mixed)")
    p.add_argument("--require", choices=("isolability", "detectability"), default="isolability",
                   help="what the sensors must achieve (default: isolability, which includes "
                   "detectability)")
    p.add_argument("--candidates", metavar="X,Y,...", default=None,
                   help="comma-separated unknowns that may be measured (default: all)")
    p.add_argument("--max-size", type=int_in(0, 1000, unit="sensors"), metavar="N", default=None,
                   help="largest set size to try (default: no bound)")
    p.add_argument("--json", metavar="FILE", default=None,
                   help="write the result as JSON to FILE ('-' for stdout, no table)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compute the sensor sets and print/write them."""
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.sensors import place_sensors

    check_output(args.json, "--json")
    model = load_model(args.model).restrict(args.level)
    candidates = None
    if args.candidates:
        candidates = [c.strip() for c in args.candidates.split(",") if c.strip()]
    result = place_sensors(model, causality=args.causality, require=args.require,
                           candidates=candidates, max_size=args.max_size)
    doc = result.to_json()
    if args.json == "-":
        write_json("-", doc)
        return 0
    print_result(doc, out=sys.stdout)
    if args.json:
        print(f"\nJSON written to {write_json(args.json, doc)}")
    return 0


def print_result(doc: dict[str, Any], *, out: TextIO) -> None:
    """Human-readable summary of a ``sensors`` JSON document."""
    out.write(f"model {doc['model']}, level {doc['level']}, causality {doc['causality']}, "
              f"require {doc['require']}\n")
    out.write(f"candidates: {' '.join(doc['candidates'])}\n")
    if doc["undetectable_now"]:
        out.write(f"undetectable now: {' '.join(doc['undetectable_now'])}\n")
    pairs = doc["non_isolable_now"]
    if pairs:
        out.write("not isolable now (fi from fj): "
                  + ", ".join(f"{a} from {b}" for a, b in pairs) + "\n")
    sets = doc["sets"]
    if not sets:
        out.write("no set of the candidates reaches the target"
                  + ("" if doc["complete"] else " within --max-size") + "\n")
        return
    if sets == [[]]:
        out.write("no extra measurement needed\n")
        return
    out.write(f"{len(sets)} minimal set(s) of extra measurements (smallest first):\n")
    for s in sets:
        out.write(f"  {{{', '.join(s)}}}\n")
    if not doc["complete"]:
        out.write("(search stopped at --max-size: larger minimal sets may exist)\n")
