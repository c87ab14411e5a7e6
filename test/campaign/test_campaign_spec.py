# SPDX-License-Identifier: Apache-2.0
"""Campaign files: one-line errors naming file, entry and field; expansion; packaged files."""

from __future__ import annotations

import textwrap

import pytest

from spacecraft_fdi.campaign.spec import campaign_from_dict, describe, load_campaign
from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import CampaignError
from spacecraft_fdi.sim.names import COMPONENTS

GOOD = """\
name: t
duration: 300.0
onset: 100.0
seeds: [1, 2]
configurations:
  - {name: paper, arrs: paper}
faults:
  - {targets: [uv_y, uv_x], type: bias, sizes: {small: 2.0e-4, large: 5.0e-3}}
  - {targets: wheel1, type: friction, sizes: {large: 5.0e-3}, seeds: [7]}
  - {targets: [gyro1], type: stuck}
  - {targets: [gyro2], type: dropout, sizes: {short: 2.0}}
pairs:
  - faults:
      - {target: uv_x, type: bias, size: 5.0e-3}
      - {target: wheel2, type: friction, size: 5.0e-3, delay: 5.0}
nominal: {count: 3, duration: 600.0, first_seed: 100}
"""


def _write(tmp_path, text, name="camp.yaml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def test_expansion_run_ids_counts_and_faults(tmp_path):
    c = load_campaign(_write(tmp_path, GOOD))
    kinds = [r.kind for r in c.runs]
    # 2 targets x 2 sizes x 2 seeds + 1 + (stuck: 1 size x 2 seeds) + 2 + 2 pair seeds + 3
    assert kinds.count("fault") == 8 + 1 + 2 + 2
    assert kinds.count("pair") == 2 and kinds.count("nominal") == 3
    assert [r.index for r in c.runs] == list(range(len(c.runs)))
    assert c.runs[0].run_id == "faults[0]/uv_y/bias/small/seed1"
    by_id = {r.run_id: r for r in c.runs}
    stuck = by_id["faults[2]/gyro1/stuck/last/seed1"]
    assert stuck.faults[0].magnitude is None and stuck.faults[0].start_s == 100.0
    drop = by_id["faults[3]/gyro2/dropout/short/seed2"].faults[0]
    assert (drop.start_s, drop.end_s, drop.magnitude) == (100.0, 102.0, None)
    pair = by_id["pairs[0]/uv_x.bias+wheel2.friction/pair/seed1"]
    assert [f.start_s for f in pair.faults] == [100.0, 105.0]
    assert by_id["nominal/seed102"].duration_s == 600.0
    assert c.nominal_hours == pytest.approx(0.5)
    assert "33 records" not in describe(c) and f"{len(c.runs)} runs" in describe(c)


def test_onset_distribution_depends_on_the_run_alone(tmp_path):
    base = GOOD.replace("onset: 100.0", "onset: {uniform: [50.0, 150.0]}")
    a = load_campaign(_write(tmp_path, base, "a.yaml"))
    # another entry before: the same runs keep their onsets
    b = campaign_from_dict({**{"duration": 300.0, "onset": {"uniform": [50.0, 150.0]},
                               "seeds": [1, 2]},
                            "faults": [{"targets": ["uv_y", "uv_x"], "type": "bias",
                                        "sizes": {"small": 2.0e-4, "large": 5.0e-3}}]})
    onsets_a = {r.run_id: r.onset_s for r in a.runs if r.entry == "faults[0]"}
    onsets_b = {r.run_id: r.onset_s for r in b.runs}
    assert onsets_a == onsets_b
    assert all(50.0 <= v <= 150.0 for v in onsets_a.values())
    assert len(set(onsets_a.values())) > 1


BAD = [
    ("durationx: 3\n", r"camp\.yaml:1: unknown field\(s\) \['durationx'\]"),
    ("name: x\n", r"camp\.yaml:1: missing field 'duration'"),
    ("duration: -5\nnominal: {count: 1}\n", r"camp\.yaml:1: field 'duration' must be > 0"),
    ("duration: 300\nfaults:\n  - {targets: [gyro1], type: bias, sizes: {a: 1.0e-5}}\n"
     "  - {targets: [gyro9], type: bias, sizes: {a: 1}}\n",
     r"camp\.yaml:4: faults\[1\]: field 'target': unknown component 'gyro9'"),
    ("duration: 300\nfaults:\n  - {targets: [gyro1], type: friction, sizes: {a: 1}}\n",
     r"faults\[0\]: field 'type': friction applies to wheel1\.\.wheel3, not 'gyro1'"),
    ("duration: 300\nfaults:\n  - {targets: [gyro1], type: wobble, sizes: {a: 1}}\n",
     r"faults\[0\]: field 'type': unknown fault type 'wobble'"),
    ("duration: 300\nfaults:\n  - {targets: [gyro1], type: bias}\n",
     r"faults\[0\]: missing field 'sizes'"),
    ("duration: 300\nfaults:\n  - {targets: [gyro1], type: noise, sizes: {a: -1.0}}\n",
     r"faults\[0\]: field 'sizes\.a' must be > 0 \(a noise sigma\)"),
    ("duration: 300\nfaults:\n  - {targets: [gyro1], type: bias, sizes: {a: .nan}}\n",
     r"faults\[0\]: field 'sizes\.a' must be a finite number"),
    ("duration: 300\nfaults:\n  - {targets: [gyro1], type: bias, sizes: {a: 1}, onset: 400}\n",
     r"faults\[0\]: field 'onset' \(400 s\) must be before the end of the run"),
    ("duration: 300\nfaults:\n  - {targets: [gyro1], type: bias, sizes: {a: 1}, seeds: [1, 1]}\n",
     r"faults\[0\]: field 'seeds' repeats a seed"),
    ("duration: 300\nfaults:\n  - {targets: [gyro1], type: bias, sizes: {a: 1}, colour: red}\n",
     r"faults\[0\]: unknown field\(s\) \['colour'\]"),
    ("duration: 300\npairs:\n  - faults:\n      - {target: uv_x, type: bias, size: 1}\n"
     "      - {target: uv_x, type: drift, size: 1}\n",
     r"pairs\[0\]: field 'faults': both faults target uv_x"),
    ("duration: 300\npairs:\n  - faults:\n      - {target: uv_x, type: bias, size: 1}\n"
     "      - {target: wheel1, type: friction}\n",
     r"pairs\[0\]\.faults\[1\]: missing field 'size' \(required for friction\)"),
    ("duration: 300\nnominal: {duration: 600}\n", r"nominal: missing field 'count'"),
    ("duration: 300\nnominal: {count: 0}\n", r"field 'seeds\.count' must be an integer >= 1"),
    ("duration: 300\nconfigurations:\n  - {name: a, arrs: nope.yaml}\nnominal: {count: 1}\n",
     r"configurations\[0\]: field 'arrs': no such file 'nope\.yaml'"),
    ("duration: 300\nconfigurations:\n  - {name: a, arrs: paper}\n  - {name: a, arrs: paper}\n"
     "nominal: {count: 1}\n", r"configurations: field 'name' repeats \['a'\]"),
    ("duration: 300\nconfigurations:\n  - {name: 'a b', arrs: paper}\nnominal: {count: 1}\n",
     r"configurations\[0\]: field 'name' must be a word"),
    ("duration: 300\n", r"the campaign has no run"),
    ("duration: 300\nfaults: [\n", r"camp\.yaml:\d+:\d+: not valid YAML"),
]


@pytest.mark.parametrize(("text", "match"), BAD)
def test_bad_campaign_files_get_one_line_errors(tmp_path, text, match):
    path = _write(tmp_path, text)
    with pytest.raises(CampaignError, match=match) as info:
        load_campaign(path)
    assert "\n" not in str(info.value)
    assert str(path) in str(info.value)


def test_cli_bad_file_exit_2_one_line(tmp_path, capsys):
    path = _write(tmp_path, BAD[3][0])
    assert main(["campaign", str(path), "--out", str(tmp_path / "o"), "--serial"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "faults[1]: field 'target'" in err[0]
    assert main(["campaign", str(tmp_path / "missing.yaml"), "--out", "x"]) == 2
    assert "no such campaign file" in capsys.readouterr().err


def test_cli_contradictory_options(tmp_path, capsys):
    path = _write(tmp_path, GOOD)
    assert main(["campaign", str(path), "--out", str(tmp_path / "o"), "--serial",
                 "--workers", "2"]) == 2
    assert "--serial contradicts --workers 2" in capsys.readouterr().err
    assert main(["campaign", str(path), "--out", str(tmp_path / "o"), "--scheduler",
                 "tcp://127.0.0.1:1", "--workers", "1"]) == 2
    assert "--scheduler uses the cluster's workers" in capsys.readouterr().err


def test_packaged_smoke_is_small():
    c = load_campaign("smoke")
    assert len(c.runs) <= 10 and max(r.duration_s for r in c.runs) <= 300.0
    assert [x.name for x in c.configurations] == ["paper", "selection", "gyro_separating"]


def test_packaged_standard_covers_the_issue_grid():
    from spacecraft_fdi.sim.scenario import FAULT_TYPES

    c = load_campaign("standard")
    singles = [r for r in c.runs if r.kind == "fault"]
    for comp in COMPONENTS:
        for ftype in FAULT_TYPES:
            if ftype == "friction" and not comp.startswith("wheel"):
                continue
            mine = [r for r in singles if r.faults[0].target == comp and r.faults[0].type == ftype]
            sizes = {r.size for r in mine}
            assert len(sizes) >= 3, (comp, ftype, sizes)
            for s in sizes:
                assert len({r.seed for r in mine if r.size == s}) >= 5, (comp, ftype, s)
            if ftype not in ("stuck", "dropout"):
                assert {"small", "medium", "large"} <= sizes, (comp, ftype)
    pairs = [r for r in c.runs if r.kind == "pair"]
    assert pairs and all(r.faults[0].target != r.faults[1].target for r in pairs)
    nominal = [r for r in c.runs if r.kind == "nominal"]
    assert c.nominal_hours >= 100.0 and len({r.seed for r in nominal}) >= 50
    assert [x.name for x in c.configurations] == ["paper", "selection", "gyro_separating"]


# --- issue 23: bounds before expansion, seeds that fit int64, every path checked at load ---

def test_a_billion_nominal_runs_is_refused_before_expansion(tmp_path, capsys):
    import time
    import tracemalloc

    path = _write(tmp_path, "duration: 300\nnominal: {count: 1000000000}\n")
    tracemalloc.start()
    t0 = time.perf_counter()
    with pytest.raises(CampaignError, match=r"camp\.yaml:2: nominal: 1000000000 runs here, "
                       r"1000000000 in the campaign: more than the bound of 100000 runs "
                       r"\(raise --max-total-runs"):
        load_campaign(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    # nothing expanded: the memory says it; the time bound is loose (a loaded machine is slow,
    # an expansion of a billion runs would take hours)
    assert peak < 20e6 and time.perf_counter() - t0 < 120
    assert main(["campaign", str(path), "--out", str(tmp_path / "o"), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--max-total-runs" in err[0]


def test_grid_counts_are_multiplied_before_expansion(tmp_path):
    # 3 targets x 2 sizes x 20000 seeds = 120000 runs
    path = _write(tmp_path, "duration: 300\nseeds: {first: 1, count: 20000}\nfaults:\n"
                  "  - {targets: [gyro1, gyro2, gyro3], type: bias, sizes: {a: 1.0, b: 2.0}}\n")
    with pytest.raises(CampaignError, match=r"camp\.yaml:4: faults\[0\]: 120000 runs here"):
        load_campaign(path)


BOUNDS = [
    ("duration: 1.0e+12\nnominal: {count: 1}\n",
     r"camp\.yaml:1: top level: field 'duration' \(1e\+12 s\) exceeds the per-run bound "
     r"50000 s \(raise --max-duration"),
    ("duration: 300\nnominal: {count: 1, duration: 2.0e+5}\n",
     r"camp\.yaml:2: nominal: field 'duration' \(200000 s\) exceeds the per-run bound"),
    ("duration: 300\nfaults:\n  - {targets: gyro1, type: bias, sizes: {a: 1}, duration: 1.0e+6}\n",
     r"camp\.yaml:3: faults\[0\]: field 'duration' \(1e\+06 s\) exceeds the per-run bound"),
    ("duration: 300\nnominal: {count: 4000, duration: 45000}\n",
     r"camp\.yaml:2: nominal: 5e\+04 h simulated here, 5e\+04 h in the campaign: more "
     r"than the bound of 10000 h \(raise --max-total-hours"),
    ("duration: 300\nseeds: [100000000000000000000000000]\n"
     "faults:\n  - {targets: uv_y, type: bias, sizes: {large: 5.0e-3}}\n",
     r"camp\.yaml:1: top level: field 'seeds' holds 100000000000000000000000000: seeds are "
     r"at most 9223372036854775807"),
    ("duration: 300\nnominal: {count: 2, first_seed: 9223372036854775807}\n",
     r"nominal: field 'seeds': the last seed 9223372036854775807 \+ 2 - 1 exceeds"),
    ("duration: 300\nnominal: {seeds: {first: 0, count: 9223372036854775808}}\n",
     r"nominal: 9223372036854775808 runs here"),       # fits int64; the run bound refuses
]


@pytest.mark.parametrize(("text", "match"), BOUNDS)
def test_bounds_are_one_line_errors_at_load(tmp_path, text, match):
    path = _write(tmp_path, text)
    with pytest.raises(CampaignError, match=match) as info:
        load_campaign(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_bounds_are_overridable(tmp_path, capsys):
    from spacecraft_fdi.campaign.spec import CampaignLimits

    path = _write(tmp_path, GOOD)               # 18 runs, 600 s nominal runs, 1.7 h
    assert len(load_campaign(path).runs) == 18
    for lim, match in ((CampaignLimits(max_runs=17), "more than the bound of 17 runs"),
                       (CampaignLimits(max_duration_s=599.0), "nominal: field 'duration'"),
                       (CampaignLimits(max_hours=1.0), "more than the bound of 1 h")):
        with pytest.raises(CampaignError, match=match):
            load_campaign(path, limits=lim)
    with pytest.raises(CampaignError, match=r"--max-total-runs must be a finite number > 0"):
        CampaignLimits(max_runs=0)
    assert main(["campaign", str(path), "--out", "o", "--dry-run", "--max-total-runs",
                 "17"]) == 2
    assert "bound of 17 runs" in capsys.readouterr().err
    assert main(["campaign", str(path), "--out", "o", "--dry-run", "--max-duration",
                 "nan"]) == 2
    capsys.readouterr()
    long = _write(tmp_path, "duration: 2.0e+5\nnominal: {count: 1}\n", "long.yaml")
    assert main(["campaign", str(long), "--out", "o", "--dry-run"]) == 2
    assert main(["campaign", str(long), "--out", "o", "--dry-run", "--max-duration",
                 "3e5"]) == 0
    assert "1 runs" in capsys.readouterr().out


def test_the_largest_seed_fits_the_table(tmp_path):
    from spacecraft_fdi.campaign.engine import _preflight

    c = load_campaign(_write(tmp_path, "duration: 300\nnominal: {seeds: [9223372036854775807]}\n"))
    assert c.runs[0].seed == 2**63 - 1
    _preflight(c)                                  # the int64 seed column takes it


def test_cli_defaults_agree_with_the_library():
    from spacecraft_fdi.campaign import engine, spec
    from spacecraft_fdi.cli import campaign as cli

    assert (cli.MAX_RUNS, cli.MAX_HOURS, cli.MAX_DURATION_S) == (
        spec.MAX_RUNS, spec.MAX_HOURS, spec.MAX_DURATION_S)
    assert (cli.RETRIES, cli.RUN_TIMEOUT_S, cli.NO_WORKER_TIMEOUT_S, cli.CONNECT_TIMEOUT_S) == (
        engine.RETRIES, engine.RUN_TIMEOUT_S, engine.NO_WORKER_TIMEOUT_S,
        engine.CONNECT_TIMEOUT_S)


def _config_with(field, value):
    extra = f", {field}: {value}" if field != "arrs" else ""
    arrs = value if field == "arrs" else "paper"
    return (f"duration: 300\nconfigurations:\n  - {{name: a, arrs: {arrs}{extra}}}\n"
            "nominal: {count: 1}\n")


def test_every_path_is_checked_at_load(tmp_path):
    from spacecraft_fdi.resources import config_path

    sel = config_path("selection.yaml").read_text(encoding="utf-8")
    model = str(config_path("models", "deep_space_probe.yaml"))
    (tmp_path / "other_model.yaml").write_text("name: x\n", encoding="utf-8")
    (tmp_path / "sel_other.yaml").write_text(
        sel.replace("models/deep_space_probe.yaml", str(tmp_path / "other_model.yaml")),
        encoding="utf-8")
    (tmp_path / "sel_eq.yaml").write_text(
        sel.replace("models/deep_space_probe.yaml", model).replace("C18", "C999", 1),
        encoding="utf-8")
    (tmp_path / "adir").mkdir()
    cases = [
        ("arrs", "/etc/passwd", r"configurations\[0\]: field 'arrs': not a selection file: "
         r"/etc/passwd: "),
        ("arrs", "/dev/null", r"configurations\[0\]: field 'arrs': '/dev/null' is not a "
         r"regular file"),
        ("arrs", "adir", r"field 'arrs': '.*adir' is not a regular file"),
        ("arrs", "sel_other.yaml", r"field 'arrs': .*sel_other\.yaml: a selection of the model "
         r".*other_model\.yaml, not of the campaign's model"),
        ("arrs", "sel_eq.yaml", r"field 'arrs': .*sel_eq\.yaml: ARR\d+ names equation\(s\) "
         r"\['C999'\]"),
        ("thresholds", "/etc/passwd", r"configurations\[0\]: field 'thresholds': not a "
         r"thresholds file: /etc/passwd: "),
    ]
    for field, value, match in cases:
        path = _write(tmp_path, _config_with(field, value))
        with pytest.raises(CampaignError, match=match) as info:
            load_campaign(path)
        msg = str(info.value)
        assert "\n" not in msg and msg.startswith(f"{path}:3: "), msg
    path = _write(tmp_path, "duration: 300\nsim_config: /etc/passwd\nnominal: {count: 1}\n")
    with pytest.raises(CampaignError, match=r"camp\.yaml:1: top level: field 'sim_config': "
                       r"not a simulator configuration: /etc/passwd"):
        load_campaign(path)
