# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi replay``: run the FDI core over a recorded MCAP bag, print a summary."""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import TYPE_CHECKING, Any

from spacecraft_fdi.cli._io import check_output, write_json
from spacecraft_fdi.cli._options import add_core_options, config_from_args
from spacecraft_fdi.progress import add_quiet_option

if TYPE_CHECKING:
    from pathlib import Path

    from spacecraft_fdi.bag.samples import CheckedBag


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``replay`` subcommand."""
    p = subparsers.add_parser(
        "replay",
        help="replay a recorded MCAP bag through the FDI core",
        description="Feed a rosbag2 MCAP (ours, ros2 bag record or rosbags) holding the "
        "streams of the model's interface file (its topics and message types: `spacecraft-fdi "
        "interface MODEL`) through the same FdiCore as fdi_node, as fast as it "
        "can, and print what fired and the isolation. --json writes the summary (keys: "
        "duration, first_alarm_time, fired, alarms, candidates, detection_delay when the bag "
        "has /truth/faults; warnings and stream_gaps: what is wrong with the bag). Chunk "
        "CRCs are checked; a truncated bag, a stream missing or with sample gaps, zero or "
        "backward stamps, backward log times and skipped malformed messages are warnings on "
        "stderr (--strict: exit 2).",
    )
    p.add_argument("bag", metavar="BAG", help="bag file (.mcap), rosbag2 directory "
                   "(metadata.yaml, or every .mcap in it) or the parts of a split bag",
                   nargs="+")
    add_core_options(p)
    p.add_argument("--engine", choices=("stream", "batch"), default="stream",
                   help="stream: FdiCore sample by sample (the node's code path, default); "
                   "batch: whole-recording filters (same numbers, faster)")
    p.add_argument("--json", default=None, metavar="SUMMARY",
                   help="write the summary JSON here (- for stdout)")
    p.add_argument("--out", default=None, metavar="RESULTS.mcap",
                   help="write residuals, flags, isolation and diagnostics on the node's topics")
    p.add_argument("--actions", default=None, metavar="ACTIONS.jsonl",
                   help="write the recovery actions the model's recovery table fired, one "
                   "spacecraft_fdi/action/1 JSON document a line (docs/recovery.md)")
    p.add_argument("--no-recovery", action="store_true",
                   help="do not run the model's recovery table (no actions)")
    p.add_argument("--no-glitch-gate", action="store_true",
                   help="do not reject single-sample glitches (docs/detection.md, 'Robust "
                   "front end')")
    add_bag_check_options(p)
    add_quiet_option(p)
    p.set_defaults(func=run)


PROGRESS_TICKS = 16
"""Replay progress: the message time is looked at every this many ticks (not per sample)."""


def add_bag_check_options(p: argparse.ArgumentParser) -> None:
    """``--strict`` and ``--no-crc-check`` (replay and calibrate)."""
    p.add_argument("--strict", action="store_true",
                   help="exit 2 (before running the core) when the bag has any warning")
    p.add_argument("--no-crc-check", action="store_true",
                   help="do not check chunk/data CRCs (read an edited or damaged bag anyway)")


def read_checked(args: argparse.Namespace, bag: str | Path | list[str],
                 config: Any = None) -> CheckedBag:
    """Read ``bag`` with :func:`~spacecraft_fdi.bag.samples.read_bag_checked`, print each
    warning on stderr (``spacecraft-fdi COMMAND: warning: ...``); with ``--strict`` any
    warning is a :class:`~spacecraft_fdi.errors.BagError`. Returns the ``CheckedBag``."""
    from spacecraft_fdi.bag.samples import read_bag_checked
    from spacecraft_fdi.errors import BagError

    iface = None
    if config is not None:
        from spacecraft_fdi.fdi.pipeline import load_pipeline_interface

        iface = load_pipeline_interface(config)
    checked = read_bag_checked(bag, crc_check=not args.no_crc_check, interface=iface)
    warnings = checked.report.warnings
    from spacecraft_fdi.progress import echo

    for w in warnings:   # through an open progress bar (calibrate), never on its line
        echo(f"spacecraft-fdi {args.command}: warning: {w.message}")
    if warnings and args.strict:
        raise BagError(f"{_name(bag)}: {len(warnings)} warning(s) and --strict "
                       f"(first: {warnings[0].kind}, {warnings[0].source})")
    return checked


def _name(bag: str | Path | list[str]) -> str:
    if isinstance(bag, (list, tuple)):
        return str(bag[0]) if len(bag) == 1 else f"{bag[0]} (+{len(bag) - 1} files)"
    return str(bag)


def run(args: argparse.Namespace) -> int:
    """Replay and print the summary."""
    from spacecraft_fdi import progress

    with progress.using(progress.from_args(args)):
        return _run(args)


def _ticking(callback: Any, step: Any, start_s: float) -> Any:
    """``callback`` (or nothing) plus the progress ``step`` every :data:`PROGRESS_TICKS`
    outputs, with the message time (s from the start) reached."""
    n = [0]

    def sink(o: Any) -> None:
        if callback is not None:
            callback(o)
        n[0] += 1
        if n[0] >= PROGRESS_TICKS:
            n[0] = 0
            step(int(o.stamp_s - start_s), "")

    return sink


def _write_lines(dest: str, lines: list[str]) -> None:
    """Write ``lines`` (one JSON document each) to ``dest``, naming it in a failure."""
    from pathlib import Path

    from spacecraft_fdi.errors import ConfigError

    path = Path(dest)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("".join(t + "\n" for t in lines), encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write the actions: {exc.strerror or exc}") from None


def _run(args: argparse.Namespace) -> int:
    from spacecraft_fdi import progress
    from spacecraft_fdi.fdi.replay import replay_samples

    check_output(args.json, "--json")
    check_output(args.out, "--out")
    check_output(args.actions, "--actions")
    config = config_from_args(args)
    if args.no_glitch_gate:
        import dataclasses

        from spacecraft_fdi.contract import GlitchSettings

        config = dataclasses.replace(config, glitch=GlitchSettings.off())
    bag = args.bag[0] if len(args.bag) == 1 else args.bag
    t0 = time.perf_counter()
    checked = read_checked(args, bag, config)
    data = checked.samples
    t_read = time.perf_counter() - t0
    writer = None
    callback = None
    try:
        if args.out:
            from spacecraft_fdi.ros.results import ResultsWriter

            writer = ResultsWriter.for_config(args.out, config)
            callback = writer.write
        actions_out: list[str] = []

        def on_action(a: Any) -> None:
            if writer is not None:
                writer.write_action(a)
            actions_out.append(a.to_text())

        try:
            t1 = time.perf_counter()
            start = data.start_s or 0.0
            span = max((st for _s, st, _v in data.samples), default=start) - start
            with progress.task("replay", max(1, math.ceil(span)),
                               unit="s message time") as step:
                result = replay_samples(data, config=config, engine=args.engine,
                                        callback=_ticking(callback, step, start),
                                        keep_outputs=False,
                                        recovery=not args.no_recovery, on_action=on_action)
            t_run = time.perf_counter() - t1
        finally:
            if writer is not None:
                writer.close()
    except OSError as exc:
        from spacecraft_fdi.errors import BagError

        raise BagError(f"{args.out}: cannot write the results MCAP: {exc.strerror or exc}") \
            from None
    s = result.summary
    s.update(checked.report.summary_fields())
    s["timing"] = {"read_s": round(t_read, 3), "run_s": round(t_run, 3)}
    if args.actions:
        _write_lines(args.actions, actions_out)
    if args.json:  # "-": JSON alone on stdout, the readable summary on stderr
        write_json(args.json, s)
    out = sys.stderr if args.json == "-" else sys.stdout
    out.write(f"replayed {_name(bag)}: {s['duration']:.1f} s, {s['ticks']} ticks, "
              f"{len(data.samples)} samples (read {t_read:.2f} s, run {t_run:.2f} s)\n")
    out.write(f"residuals: {' '.join(s['arrs'])}\n")
    if s["fired"] or s.get("monitor_alarms"):
        first = s["first_alarm_time"]
        out.write(f"first alarm: {'-' if first is None else f'{first:.1f} s'}; fired: "
                  f"{' '.join(s['fired']) or '-'}\n")
        for a in s.get("monitor_alarms", [])[:8]:
            out.write(f"monitor: {a['signal']} {a['verdict']} at {a['time']:.1f} s\n")
        cands = "  ".join("[" + ", ".join(g) + "]" for g in s["candidates"]) or "(none)"
        out.write(f"candidates: {cands}\n")
        diags = s.get("diagnoses") or []
        out.write("diagnoses: " + ("  ".join("[" + ", ".join(d["faults"]) + "]"
                                             for d in diags[:5]) or "(none: unexplained)")
                  + "\n")
        for f, e in (s.get("estimates") or {}).items():
            out.write(f"estimate {f}: {e['shape']} {e['value']:.4g} +- {e['sigma']:.2g} "
                      f"(from {e['residual']})\n")
        for sig, e in (s.get("reconstructed") or {}).items():
            got = (f"{e['ticks']} ticks from {e['first_time']:.1f} s via "
                   f"{', '.join(e['residuals'])}, last {e['value']:.6g} +- {e['sigma']:.2g}"
                   if e["ticks"] else "no value")
            none = (f"; {e['without']} ticks without ({'; '.join(e['reasons'])})"
                    if e["without"] else "")
            out.write(f"reconstructed {sig} ({e['component']}): {got}{none}\n")
    else:
        out.write("no alarm\n")
    for a in result.actions[:20]:
        what = a.kind.value + (f" {a.target}" if a.target else "") + \
            (f" -> {a.to}" if a.to else "") + (f" '{a.command}'" if a.command else "")
        out.write(f"action: {what} at {a.stamp_s - (data.start_s or 0.0):.1f} s (rule "
                  f"{a.rule}, diagnosis [{', '.join(a.diagnosis)}])\n")
    if len(result.actions) > 20:
        out.write(f"... {len(result.actions) - 20} more actions\n")
    if "detection_delay" in s:
        d = s["detection_delay"]
        out.write(f"fault onset {s['fault_onset']:.1f} s; detection delay "
                  f"{'-' if d is None else f'{d:.1f} s'}\n")
    bad = {st: g for st, g in s.get("glitches", {}).items() if g["samples"]}
    if bad:
        text = "; ".join(f"{st} {g['samples']} (" + ", ".join(
            f"{k} {n}" for k, n in g["channels"].items() if n) + ")" for st, g in bad.items())
        sys.stderr.write(f"spacecraft-fdi replay: warning: glitches rejected (single samples "
                         f"implausible relative to their neighbours): {text}\n")
        out.write(f"glitches rejected: {text}\n")
    if s["warnings"]:
        out.write(f"{len(s['warnings'])} bag warning(s) (on stderr; 'warnings' in --json)\n")
    if args.out:
        out.write(f"wrote {args.out}\n")
    return 0
