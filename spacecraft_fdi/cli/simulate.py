# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi simulate``: run a scenario and write a rosbag2 MCAP (what sim_node
publishes, plus ground truth on /truth/*).

Without ``--model`` it runs the probe's dedicated closed-loop simulator (``spacecraft_fdi.sim``);
with ``--model M`` the model-driven simulator (``spacecraft_fdi.modelsim``) integrates M for a
model scenario file and writes the topics of the interface file (``--interface``, default the
one beside the model), plus /truth/faults and /truth/states (docs/simulator.md, "Model-driven
simulator")."""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

from spacecraft_fdi.cli._io import check_output
from spacecraft_fdi.cli._types import float_in, int_in, seed

MAX_DURATION_S = 1.0e6
"""Default ``--max-duration``, s (about 11.6 days): at the packaged rates 3.3 GB of zstd MCAP
(12 GB uncompressed) in about 16 min, measured from 1000 s runs; a 1e9 s typo is refused before
the file is opened, a longer run needs ``--max-duration`` raised on purpose."""

MAX_MESSAGES = 100_000_000
"""Default ``--max-messages``: most messages one ``simulate`` writes (rates x duration, summed
over the topics, checked before the simulation starts and the file is opened). The packaged
rates (71 messages/s) reach it after 1.4e6 s, beyond the default ``--max-duration``; at the
10 kHz ``rates:`` a configuration allows (70 000 messages/s) after 24 min instead of days at
3.6 MB/s. About 170 bytes per message uncompressed (the probe's topics): 17 GB."""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = subparsers.add_parser(
        "simulate",
        help="simulate a scenario and write an MCAP bag",
        description="Simulate a scenario and write a rosbag2-compatible MCAP. Without --model: "
        "the packaged probe's dedicated closed-loop simulator (attitude dynamics, estimator, "
        "controller, sensors, faults), its topics exactly as sim_node publishes them, plus "
        "ground truth on /truth/*. With --model: the "
        "model-driven simulator integrates that model for a model scenario file and writes "
        "the topics of its interface file, plus /truth/faults and /truth/states.",
    )
    p.add_argument("--scenario", required=True, metavar="NAME|FILE",
                   help="packaged scenario (nominal, case1..case5) or a scenario YAML file; "
                   "with --model: a model scenario file, or a name in scenarios/NAME/ beside "
                   "the model's models/NAME.yaml")
    p.add_argument("--model", default=None, metavar="FILE",
                   help="run the model-driven simulator on this model file instead of the "
                   "probe's closed-loop simulator")
    p.add_argument("--interface", default=None, metavar="FILE",
                   help="with --model: interface file (topics, types, fields; default the one "
                   "beside the model: .../interfaces/<model file name>)")
    p.add_argument("--duration", type=float_in(0.0, 1.0e12, low_open=True, unit="s"), default=None,
                   metavar="S",
                   help="simulated time in s (default: the scenario's)")
    p.add_argument("--seed", type=seed, default=None, metavar="N",
                   help="noise seed (default: the scenario's)")
    p.add_argument("--config", default=None, metavar="FILE",
                   help="simulator configuration (default: packaged config/sim.yaml)")
    p.add_argument("--no-truth", action="store_true", help="omit the /truth/* topics")
    p.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd")
    p.add_argument("--max-duration", type=float_in(0.0, 1.0e12, low_open=True, unit="s"),
                   default=MAX_DURATION_S, metavar="S",
                   help="refuse to simulate longer than this, s (default "
                   f"{MAX_DURATION_S:g} s, about 11.6 days: a bound on the output size)")
    p.add_argument("--max-messages", type=int_in(1, 10**15, unit="messages"),
                   default=MAX_MESSAGES, metavar="N",
                   help="refuse a run that would write more messages than this (rates x "
                   f"duration over every topic; default {MAX_MESSAGES:.0e}: a bound on the "
                   "output size at any rate)")
    p.add_argument("--out", required=True, metavar="FILE.mcap", help="output MCAP file")
    from spacecraft_fdi.progress import add_quiet_option

    add_quiet_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Simulate and write the bag; print a one-line summary (progress in simulated time on
    stderr)."""
    from spacecraft_fdi import progress

    with progress.using(progress.from_args(args)):
        return _run(args)


def _sim_task(duration_s: float) -> Any:
    """The progress task of a simulation: simulated seconds of ``duration_s``."""
    from spacecraft_fdi import progress

    return progress.task("simulate", max(1, math.ceil(duration_s)), unit="s simulated")


def _run(args: argparse.Namespace) -> int:
    from spacecraft_fdi.errors import BagError, ScenarioError

    if args.model is not None:
        return _run_model(args)
    if args.interface is not None:
        raise ScenarioError("--interface needs --model (the probe's simulator writes the "
                            "packaged probe interface)")
    from spacecraft_fdi.ros.simbag import write_sim_bag
    from spacecraft_fdi.sim import Simulator, load_scenario, load_sim_config

    config = load_sim_config(args.config)
    scenario = load_scenario(args.scenario)
    if args.duration is not None and not args.duration > 0:
        raise ScenarioError(f"--duration must be > 0 s, got {args.duration}")
    if not args.max_duration > 0:
        raise ScenarioError(f"--max-duration must be > 0 s, got {args.max_duration}")
    duration = scenario.duration if args.duration is None else args.duration
    if duration > args.max_duration:
        what = "--duration" if args.duration is not None else \
            f"{scenario.path or scenario.name}: field 'duration'"
        raise ScenarioError(f"{what} ({duration:g} s) exceeds --max-duration "
                            f"({args.max_duration:g} s); raise --max-duration to run it")
    sim = Simulator(config, scenario, seed=args.seed, duration=args.duration,
                    truth=not args.no_truth)
    _check_messages(args, sim.message_counts(), duration,
                    f"the rates of {config.path or 'the configuration'}")
    check_output(args.out, "--out")
    t0 = time.monotonic()
    try:
        with _sim_task(sim.duration) as step:
            counts = write_sim_bag(args.out, sim, compression=args.compression,
                                   progress=lambda t: step(int(t), ""))
    except OSError as exc:
        raise BagError(f"{args.out}: cannot write the MCAP bag: {exc.strerror or exc}") from None
    wall = time.monotonic() - t0
    total = sum(counts.values())
    print(f"{args.out}: scenario {scenario.name} seed {sim.seed}, {sim.duration:g} s simulated "
          f"in {wall:.2f} s, {total} messages on {len(counts)} topics")
    return 0


def _run_model(args: argparse.Namespace) -> int:
    """``simulate --model M --interface I --scenario S --out X.mcap``."""
    from spacecraft_fdi.bag.modelbag import write_model_bag
    from spacecraft_fdi.errors import BagError, ScenarioError
    from spacecraft_fdi.interface import interface_path_for, load_interface
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.modelsim import compile_model, load_model_scenario, simulate
    from spacecraft_fdi.modelsim.scenario import scenario_path_for

    if args.config is not None:
        raise ScenarioError("--config is the probe simulator's configuration; it does not "
                            "apply with --model")
    if args.duration is not None and not args.duration > 0:
        raise ScenarioError(f"--duration must be > 0 s, got {args.duration}")
    if not args.max_duration > 0:
        raise ScenarioError(f"--max-duration must be > 0 s, got {args.max_duration}")
    model = load_model(args.model)
    iface_path = args.interface if args.interface is not None else \
        interface_path_for(args.model)
    interface = load_interface(iface_path, model=model)
    scenario = load_model_scenario(scenario_path_for(args.model, args.scenario))
    duration = scenario.duration if args.duration is None else args.duration
    if duration > args.max_duration:
        what = "--duration" if args.duration is not None else \
            f"{scenario.source}: field 'duration'"
        raise ScenarioError(f"{what} ({duration:g} s) exceeds --max-duration "
                            f"({args.max_duration:g} s); raise --max-duration to run it")
    samples = max(1, round(duration * scenario.rate_hz))
    topics = [s.topic for s in interface.streams]
    if not args.no_truth:
        from spacecraft_fdi.bag.modelbag import TRUTH_FAULTS_TOPIC, TRUTH_STATES_TOPIC

        topics += [TRUTH_FAULTS_TOPIC, TRUTH_STATES_TOPIC]
    _check_messages(args, dict.fromkeys(topics, samples), duration,
                    f"{scenario.source}: field 'rate_hz' ({scenario.rate_hz:g} Hz)")
    check_output(args.out, "--out")
    t0 = time.monotonic()
    system = compile_model(model.restrict(scenario.level))
    with _sim_task(duration) as step:
        result = simulate(system, scenario, seed=args.seed, duration=args.duration,
                          progress=lambda t: step(int(t), ""))
    try:
        counts = write_model_bag(result, interface, args.out, truth=not args.no_truth,
                                 compression=args.compression)
    except OSError as exc:
        raise BagError(f"{args.out}: cannot write the MCAP bag: {exc.strerror or exc}") from None
    wall = time.monotonic() - t0
    print(f"{args.out}: model {model.name} (level {system.level}) scenario {scenario.name} "
          f"seed {result.seed}, {len(result.stamps_ns)} samples "
          f"({len(result.stamps_ns) / scenario.rate_hz:g} s) in {wall:.2f} s, "
          f"{sum(counts.values())} messages on {len(counts)} topics")
    return 0


def _check_messages(args: argparse.Namespace, counts: dict[str, int], duration: float,
                    rates: str) -> None:
    """Refuse a run whose message count (``counts``: topic or stream -> messages) exceeds
    ``--max-messages``, naming the count, the duration and where the rates come from."""
    from spacecraft_fdi.errors import ScenarioError

    total = sum(counts.values())
    if total > args.max_messages:
        raise ScenarioError(f"{duration:g} s at {rates} would write {total} messages on "
                            f"{len(counts)} topics, more than --max-messages "
                            f"({args.max_messages}); shorten the run, lower the rates or raise "
                            "--max-messages")
