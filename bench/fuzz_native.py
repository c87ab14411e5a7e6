# SPDX-License-Identifier: Apache-2.0
"""Fuzz harness of the native kernels: each C kernel against its Python twin on random and
damaged inputs, for a time budget, reporting every difference.

The robustness claim of docs/ARCHITECTURE.md ("Native kernels") rests on this harness. Each
round draws a seed, builds an input for every kernel (random structures for the MSO search
and the cover search; extreme samples, NaN, +-inf, 1e308 and subnormals for the monitor,
persistence, sequential test and SVF tick; truncated, bit-flipped and spliced buffers for the
CDR decoders and MCAP chunk records) and runs the kernel and its twin through the one switch
(``spacecraft_fdi/native``). Outcomes are compared exactly: the same value (``repr``, so NaN
payloads and signed zeros count) or the same exception type and message. A difference is
printed with its kernel and seed (re-run one with ``--seed S --rounds 1``) and makes the exit
status 1.

Usage::

    python bench/fuzz_native.py --seconds 60          # all kernels, one minute
    python bench/fuzz_native.py --kernel cdr --rounds 5000

For a sanitizer run, build the extensions with ASan/UBSan first and preload the runtime:

    CFLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer -O1" \\
        python setup.py build_ext --inplace --force
    LD_PRELOAD=$(gcc -print-file-name=libasan.so) ASAN_OPTIONS=detect_leaks=0 \\
        python bench/fuzz_native.py --seconds 600
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from spacecraft_fdi import native

EXTREMES = (0.0, -0.0, 1e308, -1e308, math.inf, -math.inf, math.nan, 5e-324, 1.0, -1.0)


def _outcome(fn: Callable[[], Any]) -> tuple[str, str]:
    try:
        return ("ok", repr(fn()))
    except Exception as exc:
        return ("raise", f"{type(exc).__name__}: {exc}")


def _values(rng: np.random.Generator, n: int, scale: float = 1.0) -> list[float]:
    x = rng.normal(0.0, scale, n)
    k = rng.integers(0, max(1, n // 10) + 1)
    idx = rng.integers(0, n, k) if n else []
    out = x.tolist()
    for i in idx:
        out[int(i)] = float(rng.choice(EXTREMES))
    return out


def case_mso(rng: np.random.Generator, engine: str) -> Any:
    from spacecraft_fdi.analysis.structure.mso import find_mso_masks

    n = int(rng.integers(1, 16))
    inc = [int(rng.integers(0, 1 << int(rng.integers(1, 9)))) for _ in range(n)]
    return sorted(find_mso_masks(inc, engine=engine, limit=100_000))


def case_cover(rng: np.random.Generator, engine: str) -> Any:
    from spacecraft_fdi.analysis.signature import signature_matrix
    from spacecraft_fdi.selection import exact
    from spacecraft_fdi.selection.cover import directional_matrices, reduce_rows
    from spacecraft_fdi.selection.synthetic import random_arrs

    arrs, faults = random_arrs(n_arrs=int(rng.integers(3, 30)), n_faults=int(rng.integers(2, 12)),
                               density=float(rng.uniform(0.1, 0.6)),
                               seed=int(rng.integers(0, 2**31)))
    a = reduce_rows(directional_matrices(arrs, faults)[2])
    h = signature_matrix(arrs, faults)
    r = exact.min_cover(a, h, directional=True, engine=engine, node_limit=200_000)
    return (r.status, r.count, None if r.x is None else r.x.tolist())


def case_monitor(rng: np.random.Generator, engine: str) -> Any:
    from spacecraft_fdi.detection.monitors import ChannelMonitor, ChannelSettings

    rail = float(rng.uniform(0.1, 10.0)) if rng.random() < 0.7 else None
    s = ChannelSettings("x", lsb=float(rng.choice([0.0, 1e-3])),
                        noise_sigma=float(rng.uniform(1e-3, 1.0)) if rng.random() < 0.7 else None,
                        frozen_samples=int(rng.integers(2, 40)),
                        noise_window=int(rng.integers(10, 200)), rail=rail,
                        range=(-5.0, 5.0) if rng.random() < 0.5 else None,
                        repeat=int(rng.integers(1, 4)))
    mon = ChannelMonitor(s, engine=engine)
    xs = _values(rng, int(rng.integers(1, 800)), float(rng.uniform(0.01, 3.0)))
    return [mon.update(v) for v in xs]


def case_detect(rng: np.random.Generator, engine: str) -> Any:
    from spacecraft_fdi.detection.persistence import Persistence
    from spacecraft_fdi.detection.sequential import SequentialParams, SequentialTest

    n = int(rng.integers(1, 6))
    per = Persistence(n, on=int(rng.integers(1, 5)), off=int(rng.integers(1, 8)),
                      latch=bool(rng.random() < 0.2), engine=engine)
    params = [SequentialParams(block_ticks=int(rng.integers(1, 20)), k=0.5, h=4.0, mu=0.0,
                               sigma=float(rng.uniform(0.1, 2.0)),
                               window_blocks=int(rng.integers(0, 30)), window_limit=0.5)
              if rng.random() < 0.7 else None for _ in range(n)]
    seq = SequentialTest(params, engine=engine)
    out = []
    tick = int(rng.integers(-1000, 1000))
    for _ in range(int(rng.integers(1, 400))):
        tick += int(rng.choice([1, 1, 1, 2, 0, 50]))
        v = _values(rng, n, 2.0)
        valid = [bool(b) for b in rng.random(n) > 0.05]
        out.append((tuple(per.step(v, [2.0] * n, invalid=[not b for b in valid])),
                    tuple(seq.step(tick, v, valid))))
    return out


_BANK: list[Any] = []


def case_svf(rng: np.random.Generator, engine: str) -> Any:
    if not _BANK:
        from spacecraft_fdi.contract import FdiConfig
        from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs

        _BANK.append(build_pipeline(FdiConfig.default(arrs=resolve_arrs("paper"))).bank)
    bank = _BANK[0]
    st = bank.stream(engine=engine)
    ns = len(bank.signals)
    return [st.step(_values(rng, ns, float(rng.uniform(0.01, 100.0))))
            for _ in range(int(rng.integers(1, 300)))]


def case_lfilter(rng: np.random.Generator, engine: str) -> Any:
    """A random recursive filter (1 to 8 taps each side, any a[0] but 0) over a random signal
    with non-finite and huge values; NaNs compared as NaN."""
    from spacecraft_fdi.residuals.compile import lfilter

    b = _values(rng, int(rng.integers(1, 9)), float(rng.uniform(0.01, 100.0)))
    a = _values(rng, int(rng.integers(2, 9)), float(rng.uniform(0.01, 2.0)))
    if a[0] == 0.0 or a[0] != a[0]:
        a[0] = 1.0
    x = np.array(_values(rng, int(rng.integers(1, 500)), float(rng.uniform(1e-6, 1e6))))
    y = lfilter(b, a, x, native.kernel("lfilter", engine))
    return np.where(np.isnan(y), math.nan, y).tobytes()


def _damage(rng: np.random.Generator, buf: bytes) -> bytes:
    b = bytearray(buf)
    kind = int(rng.integers(0, 4))
    if kind == 0 and b:
        return bytes(b[:int(rng.integers(0, len(b)))])
    if kind == 1 and b:
        for _ in range(int(rng.integers(1, 4))):
            b[int(rng.integers(0, len(b)))] ^= 1 << int(rng.integers(0, 8))
        return bytes(b)
    if kind == 2:
        return bytes(b) + bytes(rng.integers(0, 256, int(rng.integers(1, 16))).tolist())
    return bytes(b)


def case_cdr(rng: np.random.Generator, engine: str) -> Any:
    from spacecraft_fdi.bag import cdr

    n = int(rng.integers(0, 5))
    names = tuple(f"j{i}" for i in range(n))
    buf = cdr.encode_joint_state(int(rng.integers(0, 2**31)), int(rng.integers(0, 10**9)),
                                 "f" * int(rng.integers(0, 9)), names, _values(rng, n),
                                 _values(rng, n), _values(rng, n))
    buf = _damage(rng, buf)
    return [_outcome(lambda name=name: cdr.decoder(name, engine)(buf))
            for name in cdr.DECODERS]


_CHUNKS: list[Any] = []


def case_mcap(rng: np.random.Generator, engine: str) -> Any:
    """A damaged chunk of a real recording through the scan (the wanted tables of the file)."""
    from pathlib import Path

    from spacecraft_fdi.bag import reader

    if not _CHUNKS:
        import tempfile

        from spacecraft_fdi.ros.simbag import write_sim_bag
        from spacecraft_fdi.sim import Simulator, load_scenario, load_sim_config

        path = Path(tempfile.mkdtemp(prefix="fuzz-")) / "run.mcap"
        write_sim_bag(path, Simulator(load_sim_config(), load_scenario("case3"), duration=4.0),
                      compression="none")
        data = path.read_bytes()
        _CHUNKS.append(data)
    data = _damage(rng, _CHUNKS[0][8:])
    rows: list[Any] = []

    def scan() -> Any:
        with native.use(engine):
            ok = reader._chunk_messages(Path("fuzz.mcap"), data, {}, {}, None, rows, None)
        return ok, len(rows)
    return _outcome(scan)


def case_sim(rng: np.random.Generator, engine: str) -> Any:
    """A run without faults of random seed and length (the C closed loop's domain)."""
    from spacecraft_fdi.sim import load_scenario, load_sim_config
    from spacecraft_fdi.sim.simulator import simulate

    with native.use(engine):
        res = simulate(load_sim_config(), load_scenario("nominal"),
                       seed=int(rng.integers(0, 2**31)),
                       duration=float(rng.uniform(0.05, 30.0)), truth=False)
    return {k: (d.stamps_ns.tobytes(), d.values.tobytes()) for k, d in res.streams.items()}


CASES: dict[str, Callable[[np.random.Generator, str], Any]] = {
    "mso": case_mso, "cover": case_cover, "monitor": case_monitor, "detect": case_detect,
    "svf": case_svf, "lfilter": case_lfilter, "cdr": case_cdr, "mcap": case_mcap,
    "sim": case_sim,
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=30.0, help="time budget (s)")
    p.add_argument("--rounds", type=int, default=None, help="rounds (instead of --seconds)")
    p.add_argument("--seed", type=int, default=0, help="first seed")
    p.add_argument("--kernel", choices=sorted(CASES), action="append",
                   help="kernel(s) to fuzz (default: all)")
    args = p.parse_args(argv)
    missing = [k for k, ok in native.available().items() if not ok]
    if missing:
        print(f"fuzz_native: not built: {', '.join(missing)} (nothing to compare)",
              file=sys.stderr)
        return 2
    kernels = args.kernel or sorted(CASES)
    calls = dict.fromkeys(kernels, 0)
    diffs = 0
    t0 = time.monotonic()
    seed = args.seed
    while True:
        if args.rounds is not None and seed - args.seed >= args.rounds:
            break
        if args.rounds is None and time.monotonic() - t0 > args.seconds:
            break
        for k in kernels:
            got = _outcome(lambda k=k, s=seed: CASES[k](np.random.default_rng(s), "native"))
            want = _outcome(lambda k=k, s=seed: CASES[k](np.random.default_rng(s), "python"))
            calls[k] += 1
            if got != want:
                diffs += 1
                print(f"DIFF kernel={k} seed={seed}\n  native: {got[1][:300]}\n"
                      f"  python: {want[1][:300]}")
        seed += 1
    took = time.monotonic() - t0
    print(f"fuzz_native: {sum(calls.values())} cases in {took:.1f} s "
          f"({', '.join(f'{k} {n}' for k, n in calls.items())}); differences: {diffs}")
    return 1 if diffs else 0


if __name__ == "__main__":
    raise SystemExit(main())
