# SPDX-License-Identifier: Apache-2.0
"""Benchmark: which faults get a size estimate, before and after signal-dependent
coefficients (issue 22 item 7; ``fdi/estimation.py``), and their accuracy on simulated cases.

**Coverage.** For each packaged example (probe, skewed gyros, thermal loop: the pipeline of
its packaged configuration, sensor hypotheses included) and the two power test models
(test/data/power/models/power.yaml and test/data/power_subsystem.yaml: no packaged selection,
so every structural ARR the generator derives within ``TimeBudget.interactive(120)``): per
detectable fault, the residuals through which it has a constant-coefficient response (what
was estimable before: ``direct``, ``derivative``, ``integral``) and those through which it
has a signal-dependent coefficient ``r = c(signals) f`` (new). A fault is *estimable* when
either exists; the diagnosis's supporting residuals decide at run time which is used (a
constant one first).

**Accuracy.** The thermal loop with its selection less MSO4 and MSO5 (the residuals where the
heater-current sensor fault ``f_I`` has a constant coefficient): ``f_I`` is then seen only by
MSO7 (heater power ``V_bus * (y_I - f_I)``, a coefficient read per tick from the filtered
signals). Simulated ``f_I`` faults from t = 600 s of the packaged 1200 s scenario, replayed
through the streaming core and the batch engine.

Run: ``python bench/bench_estimates.py [--no-write] [--skip-power]``
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time
from pathlib import Path
from typing import Any

from results import RESULTS, write_section

HEADING = "## Fault-size estimates through signal-dependent coefficients (issue 22 item 7)"
ROOT = Path(__file__).resolve().parent.parent


def pipeline_coverage(name: str) -> tuple[list[tuple[str, list[str], list[str]]], float]:
    from spacecraft_fdi.contract import FdiConfig
    from spacecraft_fdi.fdi.pipeline import build_pipeline
    from spacecraft_fdi.resources import config_path

    t = time.process_time()
    cfg = FdiConfig.default() if name == "deep_space_probe" else \
        FdiConfig.for_model(config_path("models", f"{name}.yaml"))
    p = build_pipeline(cfg)
    rows = []
    for f in p.faults:
        if not any(f in v for v in p.signature.values()):
            continue
        const = [r for r, fs in p._response.items() if f in fs]
        mod = [r for r, fs in p.coefficients.items() if f in fs]
        rows.append((f, const, mod))
    return rows, time.process_time() - t


def generic_coverage(path: Path) -> tuple[list[tuple[str, list[str], list[str]]], float, str]:
    from spacecraft_fdi import budget
    from spacecraft_fdi.analysis import analyze
    from spacecraft_fdi.errors import ResidualError
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.residuals.generate import generate_residual
    from spacecraft_fdi.residuals.sensitivity import (
        ESTIMABLE,
        fault_coefficients,
        fault_sensitivity,
        signal_coefficient,
    )

    t = time.process_time()
    model = load_model(path)
    arrs = analyze(model, mode="structural").arrs
    params = dict(model.parameters)
    const: dict[str, list[str]] = {f: [] for f in model.faults}
    mod: dict[str, list[str]] = {f: [] for f in model.faults}
    seen: set[str] = set()
    made = 0
    with budget.session(budget.TimeBudget.interactive(120.0)) as ses:
        for a in arrs:
            if ses.remaining() <= 0:
                break
            try:
                r = generate_residual(model, a)
            except (ResidualError, budget.BudgetExceeded):
                continue
            made += 1
            for f in model.faults:
                cls = fault_sensitivity(r, f, faults=model.faults, parameters=params)
                if cls == "none":
                    continue
                seen.add(f)
                if cls in ESTIMABLE and fault_coefficients(
                        r, f, faults=model.faults, parameters=params, cls=cls) is not None:
                    const[f].append(a.id)
                elif cls == "modulated":
                    ok, c = budget.attempt(2.0, "coefficient", signal_coefficient, r, f,
                                           faults=model.faults, parameters=params)
                    if ok and c is not None:
                        mod[f].append(a.id)
    rows = [(f, const[f], mod[f]) for f in model.faults if f in seen]
    return rows, time.process_time() - t, f"{made} of {len(arrs)} structural ARRs derived"


def accuracy_cases() -> list[dict[str, Any]]:
    from spacecraft_fdi.contract import FdiConfig
    from spacecraft_fdi.fdi.pipeline import load_pipeline_interface
    from spacecraft_fdi.fdi.replay import BagSamples, replay_samples
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.modelsim import compile_model, simulate, stream_samples
    from spacecraft_fdi.modelsim.scenario import load_model_scenario, scenario_path_for
    from spacecraft_fdi.resources import config_path
    from spacecraft_fdi.selection import load_selection

    mpath = config_path("models", "thermal_loop.yaml")
    model = load_model(mpath)
    sel = load_selection(config_path("selections", "thermal_loop.yaml"))
    cfg = dataclasses.replace(FdiConfig.for_model(mpath), arrs=tuple(
        a for a in sel.arrs if a.id not in ("MSO4", "MSO5")))
    sc0 = load_model_scenario(scenario_path_for(model.path, "current_drift"))
    iface = load_pipeline_interface(cfg, model)
    out = []
    for typ, mag, seed in (("bias", 0.05, 1), ("bias", 0.1, 2), ("bias", -0.08, 3),
                           ("bias", 0.2, 4), ("drift", 2e-4, 5)):
        sc = dataclasses.replace(sc0, faults=(dataclasses.replace(
            sc0.faults[0], type=typ, magnitude=mag),))
        streams = stream_samples(simulate(compile_model(model.restrict(sc.level)), sc,
                                          seed=seed), iface)
        order = {n: i for i, n in enumerate(streams)}
        samples = [(n, int(st[k]) * 1e-9, tuple(float(v) for v in vals[k]))
                   for n, (st, vals) in streams.items() for k in range(len(st))]
        samples.sort(key=lambda s: (s[1], order[s[0]]))
        data = BagSamples(samples=samples, fault_onset_s=600.0,
                          counts={n: len(v[0]) for n, v in streams.items()},
                          table=iface.streams_table)
        t = time.process_time()
        res = {eng: replay_samples(data, config=cfg, engine=eng, keep_outputs=False).summary
               for eng in ("stream", "batch")}
        cpu = time.process_time() - t
        s = res["stream"]
        est = s["estimates"].get("f_I")
        out.append({"type": typ, "magnitude": mag, "seed": seed,
                    "diagnosis": s["diagnoses"][0]["faults"] if s["diagnoses"] else [],
                    "est": est, "same": s["estimates"] == res["batch"]["estimates"],
                    "cpu": cpu})
    return out


def fmt(v: list[str]) -> str:
    return ", ".join(v) if v else "-"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--skip-power", action="store_true")
    args = ap.parse_args()
    lines = [HEADING, "",
             f"`python bench/bench_estimates.py` ({platform.python_version()}, CPU seconds "
             "from `time.process_time`). Before: a constant-coefficient response (`direct`, "
             "`derivative`, `integral`); after: also a signal-dependent coefficient "
             "`r = c(signals) f` (`modulated`, linear in a plain `f`).", ""]
    models: list[tuple[str, Any]] = [(n, None) for n in
                                     ("deep_space_probe", "skewed_gyros", "thermal_loop")]
    if not args.skip_power:
        models += [("power (test/data/power)", ROOT / "test/data/power/models/power.yaml"),
                   ("power_subsystem (test/data)", ROOT / "test/data/power_subsystem.yaml")]
    summary = ["| model | detectable faults | estimable before | estimable after | "
               "(residual, fault) responses before / after | CPU s |", "|---|---|---|---|---|---|"]
    detail = ["| model | fault | constant coefficient in | signal-dependent coefficient in |",
              "|---|---|---|---|"]
    for name, path in models:
        note = ""
        if path is None:
            rows, cpu = pipeline_coverage(name)
        else:
            rows, cpu, note = generic_coverage(path)
        before = sum(1 for _f, c, _m in rows if c)
        after = sum(1 for _f, c, m in rows if c or m)
        nb = sum(len(c) for _f, c, _m in rows)
        na = nb + sum(len(m) for _f, _c, m in rows)
        summary.append(f"| {name}{' (' + note + ')' if note else ''} | {len(rows)} | {before} "
                       f"| {after} | {nb} / {na} | {cpu:.1f} |")
        for f, c, m in rows:
            detail.append(f"| {name} | {f} | {fmt(c)} | {fmt(m)} |")
        print(summary[-1], flush=True)
    acc = ["| case (f_I, from 600 s) | diagnosis | estimate | sigma | response | error | "
           "stream == batch | CPU s (both) |", "|---|---|---|---|---|---|---|---|"]
    for r in accuracy_cases():
        e = r["est"]
        if e is None:
            acc.append(f"| {r['type']} {r['magnitude']:g} | {fmt(r['diagnosis'])} | none | | | "
                       f"| {r['same']} | {r['cpu']:.1f} |")
            continue
        truth = r["magnitude"]
        err = f"{(e['value'] - truth) / truth:+.1%}" if e["shape"] == r["type"] else \
            "n/a (slope not significant: reported as its mean over the window)"
        acc.append(f"| {r['type']} {truth:g} | {fmt(r['diagnosis'])} | {e['shape']} "
                   f"{e['value']:.4g} | {e['sigma']:.2g} | {e['response']} ({e['residual']}) | "
                   f"{err} | {r['same']} | {r['cpu']:.1f} |")
        print(acc[-1], flush=True)
    lines += [*summary, "", "Per fault:", "", *detail, "",
              "Accuracy: the thermal loop's selection less MSO4 and MSO5, so that `f_I` "
              "(heater current sensor, A) is seen only through MSO7's signal-dependent "
              "coefficient; packaged noise, 1200 s, fault from 600 s:", "", *acc, ""]
    if not args.no_write:
        write_section(HEADING, "\n".join(lines) + "\n", path=RESULTS)
        print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
