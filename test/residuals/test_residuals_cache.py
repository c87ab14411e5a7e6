# SPDX-License-Identifier: Apache-2.0
"""The on-disk residual cache (spacecraft_fdi/residuals/cache.py, spacecraft_fdi/diskcache.py)
and the evaluators' closed grammar (spacecraft_fdi/residuals/program.py): same outputs with
and without it, no sympy/scipy on a warm start, invalidation, corrupt, tampered, untrusted and
unwritable caches, a model file changed during a cold start, every function of the grammar
against sympy."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from spacecraft_fdi import diskcache
from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import ConfigError, ResidualError
from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.batch import interleave, run_batch, run_streaming
from spacecraft_fdi.fdi.calibration import simulate_streams
from spacecraft_fdi.fdi.derivation import derive_residuals
from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs
from spacecraft_fdi.residuals import cache, program
from spacecraft_fdi.residuals.compile import FilterSpec
from spacecraft_fdi.resources import packaged_model_path


@pytest.fixture
def cache_dir(tmp_path, monkeypatch) -> Iterator[Path]:
    d = tmp_path / "cache"
    monkeypatch.setenv(cache.ENV_VAR, str(d))
    cache.STATS.reset()
    yield d
    cache.STATS.reset()


@pytest.fixture(scope="module")
def case3():
    streams, _onset = simulate_streams("case3", duration=120.0)
    return streams


def _entries(d: Path, kind: str) -> list[Path]:
    return sorted(d.glob(f"{kind}-*.json"))


def _outputs(pipe_or_cfg, streams) -> tuple[str, str]:
    """(batch outputs, streaming outputs) as repr: floats exactly, NaN equal to NaN."""
    pipe = pipe_or_cfg
    batch = run_batch(pipe, streams)
    stream = run_streaming(pipe.config, interleave(streams))
    return repr(batch), repr(stream)


@pytest.mark.slow
def test_cached_pipeline_gives_bit_identical_outputs(cache_dir, monkeypatch, case3):
    cfg = FdiConfig.default()
    cold = build_pipeline(cfg)
    assert cache.STATS.last == "miss" and _entries(cache_dir, "residuals")
    warm = build_pipeline(cfg)
    assert cache.STATS.last == "hit"
    assert isinstance(warm.model, cache.CachedModel)
    monkeypatch.setenv(cache.ENV_VAR, "off")
    off = build_pipeline(cfg)
    assert cache.STATS.last == "off"
    assert warm.signature == off.signature == cold.signature
    assert warm.sensitivity == off.sensitivity and warm.faults == off.faults
    assert warm._response == off._response and warm._response
    assert warm.bank.programs == off.bank.programs
    ref = _outputs(off, case3)
    monkeypatch.setenv(cache.ENV_VAR, str(cache_dir))
    assert _outputs(warm, case3) == ref
    assert _outputs(cold, case3) == ref
    # the sympy objects are still there on demand (report, calibration)
    assert [r.id for r in warm.residuals] == list(warm.residual_ids)
    assert str(warm.residuals[0].expr) == str(off.residuals[0].expr)
    assert warm.long_horizon() == off.long_horizon()
    assert set(warm.sensor_residuals) == set(off.sensor_residuals)


@pytest.mark.slow
def test_bounds_and_integrals_identical_on_the_nonlinear_bank(cache_dir):
    """The gyro-separating set has integrals and nonlinear terms: every evaluator kind."""
    from spacecraft_fdi.resources import config_path

    cfg = FdiConfig.default(selection=config_path("selection_gyro_separating.yaml"))
    a = build_pipeline(cfg)
    b = build_pipeline(cfg)
    assert cache.STATS.last == "hit"
    rng = np.random.default_rng(3)
    x = rng.normal(size=(400, len(a.signals))) * 1e-3
    ra = a.bank.batch(x, with_bounds=True)
    rb = b.bank.batch(x, with_bounds=True)
    for u, v in zip(ra, rb, strict=True):
        assert (u is None and v is None) or np.array_equal(u, v, equal_nan=True)
    sa, sb = a.bank.stream(), b.bank.stream()
    for row in x[:50]:
        assert np.array_equal(sa.step(row), sb.step(row))
        assert sa.bounds == sb.bounds


@pytest.mark.slow
def test_warm_start_imports_neither_sympy_nor_scipy(cache_dir):
    """Two fresh processes: the first fills the cache, the second builds a core from it and
    runs the batch engine (what a replay or a campaign worker does) over 30 s: with the
    native ``lfilter`` built, its filters need no ``scipy.signal``."""
    from spacecraft_fdi import native

    code = ("import sys\n"
            "import numpy as np\n"
            "from spacecraft_fdi.fdi import FdiConfig, FdiCore\n"
            "from spacecraft_fdi.fdi.batch import run_batch\n"
            "from spacecraft_fdi.residuals import cache\n"
            "core = FdiCore(FdiConfig.default())\n"
            "t = np.arange(0, 30_000_000_000, 100_000_000)\n"
            "data = {s: (t, np.zeros((t.size, k))) for s, k in (('gyro', 3), ('uv_sensor', 2),"
            " ('wheels', 3), ('torque_cmd', 3))}\n"
            "assert len(run_batch(core.pipeline, data)) == 300\n"
            "print(cache.STATS.last, sorted(m for m in ('sympy', 'scipy', 'matplotlib')\n"
            "                               if m in sys.modules))\n")
    env = {**os.environ, cache.ENV_VAR: str(cache_dir)}
    outs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=120, check=True) for _ in range(2)]
    assert outs[0].stdout.split()[0] == "miss", outs[0].stderr
    want = "hit []" if native.available()["lfilter"] else "hit ['scipy']"
    assert outs[1].stdout.strip() == want, outs[1].stderr


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["truncate", "flip", "empty", "bad_program", "bad_json"])
def test_damaged_entry_is_rebuilt_never_trusted(cache_dir, damage, case3):
    cfg = FdiConfig.default()
    ref = build_pipeline(cfg)
    (path,) = _entries(cache_dir, "residuals")
    raw = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "flip":
        i = raw.index(b'"signature"') + 20
        path.write_bytes(raw[:i] + bytes([raw[i] ^ 1]) + raw[i + 1:])
    elif damage == "empty":
        path.write_bytes(b"")
    else:
        import hashlib

        _head, _, body = raw.partition(b"\n")
        doc = json.loads(body)
        if damage == "bad_program":
            doc["bank"]["programs"][0]["out"][0] = ["system", ["c", 1.0]]
        else:
            doc["bank"]["ad"] = "not a matrix"
        body = json.dumps(doc).encode()
        path.write_bytes(hashlib.sha256(body).hexdigest().encode() + b"\n" + body)
    again = build_pipeline(cfg)
    assert cache.STATS.corrupt == 1 and cache.STATS.last == "miss"
    assert again.bank.programs == ref.bank.programs
    assert build_pipeline(cfg) is not None and cache.STATS.last == "hit"


@pytest.mark.slow
def test_key_changes_invalidate(cache_dir, tmp_path):
    arrs = resolve_arrs("paper")
    build_pipeline(FdiConfig.default(arrs=arrs, thresholds=None))
    n = len(_entries(cache_dir, "residuals"))
    build_pipeline(FdiConfig.default(arrs=arrs[:6], thresholds=None))          # ARR set
    build_pipeline(FdiConfig.default(arrs=arrs, thresholds=None, eval_rate_hz=20.0))  # rate
    build_pipeline(FdiConfig.default(arrs=arrs, thresholds=None, filter_cutoff_hz=0.2))
    assert len(_entries(cache_dir, "residuals")) == n + 3
    # the model file's content, wherever it lives
    text = packaged_model_path().read_text(encoding="utf-8")
    assert "0.05" in text
    edited = tmp_path / "deep_space_probe.yaml"
    edited.write_text(text, encoding="utf-8")
    same = cache.load_model_cached(edited)
    assert isinstance(same, cache.CachedModel)          # same bytes elsewhere: a hit
    edited.write_text(text.replace("0.05", "0.0500001", 1), encoding="utf-8")
    changed = cache.load_model_cached(edited)
    assert not isinstance(changed, cache.CachedModel)  # new bytes: parsed
    assert cache.model_sha256(changed) != same.sha256


def test_generator_version_is_part_of_the_key(cache_dir, monkeypatch):
    cfg = FdiConfig.default()
    build_pipeline(cfg)
    monkeypatch.setattr(cache, "GENERATOR_VERSION", cache.GENERATOR_VERSION + 1)
    cache._version_key.cache_clear()
    try:
        build_pipeline(cfg)
        assert cache.STATS.last == "miss"
    finally:
        cache._version_key.cache_clear()


def test_library_installs_are_part_of_the_key(cache_dir, monkeypatch, tmp_path):
    # another version of sympy/scipy/numpy is another __init__ file (path, size, mtime)
    pkg = tmp_path / "site" / "fakelib"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("__version__ = '1'\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    first = cache.installed_identity("fakelib")
    assert first[0] == str(pkg / "__init__.py") and first[1] == 18
    (pkg / "__init__.py").write_text("__version__ = '2.0'\n", encoding="utf-8")
    os.utime(pkg / "__init__.py", ns=(first[2] + 10**9, first[2] + 10**9))
    assert cache.installed_identity("fakelib") != first
    assert cache.installed_identity("no_such_library_here") == ["?"]
    assert "fakelib" not in sys.modules                      # found, never imported
    cfg = FdiConfig.default()
    build_pipeline(cfg)
    real = cache.installed_identity
    monkeypatch.setattr(cache, "installed_identity",
                        lambda m: [*real(m), "upgraded"] if m == "scipy" else real(m))
    cache._version_key.cache_clear()
    try:
        build_pipeline(cfg)
        assert cache.STATS.last == "miss"
    finally:
        cache._version_key.cache_clear()


@pytest.mark.slow
def test_edited_deriving_source_invalidates(cache_dir, monkeypatch):
    """A working tree whose generator code changed without a GENERATOR_VERSION bump."""
    cfg = FdiConfig.default()
    build_pipeline(cfg)
    monkeypatch.setattr(cache, "_source_digest", lambda: "edited")
    cache._version_key.cache_clear()
    try:
        build_pipeline(cfg)
        assert cache.STATS.last == "miss"
    finally:
        cache._version_key.cache_clear()


def test_unwritable_cache_warns_once_and_still_builds(tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    monkeypatch.setenv(cache.ENV_VAR, str(blocker / "cache"))
    cache.STATS.reset()
    with pytest.warns(cache.CacheWarning, match="residual cache disabled"):
        pipe = build_pipeline(FdiConfig.default())
    assert pipe.residual_ids and cache.STATS.write_failures == 1
    assert cache.STATS.last == "off"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build_pipeline(FdiConfig.default())         # no second warning, no failure
    assert cache.STATS.warnings == 1


def test_stream_check_runs_on_a_cache_hit(cache_dir):
    model = cache.load_model_cached(None)
    arrs = resolve_arrs("paper")
    kw = {"rate_hz": 10.0, "spec": FilterSpec(), "units": ()}
    derive_residuals(model, arrs, carried=list(model.known), **kw)
    with pytest.raises(ConfigError, match=r"residual ARR1 reads \['ux'\], which no stream"):
        derive_residuals(cache.load_model_cached(None), arrs,
                         carried=[s for s in model.known if s != "ux"], **kw)
    assert cache.STATS.last == "hit"


def test_cli_cache_info_and_clear(cache_dir, capsys):
    build_pipeline(FdiConfig.default())
    assert main(["residuals", "--cache-info"]) == 0
    out = capsys.readouterr().out
    assert str(cache_dir) in out and "residuals" in out
    assert main(["residuals", "--clear-cache"]) == 0
    assert "removed" in capsys.readouterr().out
    assert not _entries(cache_dir, "residuals")
    assert main(["residuals", "--cache-info", "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["entries"] == {} and doc["dir"] == str(cache_dir)


# -- issue 23: no code from disk -------------------------------------------------------------
def _rewrite(path: Path, edit) -> None:
    """Edit an entry's JSON document and re-checksum it (what an attacker would do)."""
    import hashlib

    _head, _, body = path.read_bytes().partition(b"\n")
    doc = json.loads(body)
    edit(doc)
    body = json.dumps(doc).encode()
    path.write_bytes(hashlib.sha256(body).hexdigest().encode() + b"\n" + body)


def test_an_entry_holds_no_code(cache_dir):
    build_pipeline(FdiConfig.default())
    (path,) = _entries(cache_dir, "residuals")
    doc = json.loads(path.read_bytes().partition(b"\n")[2])
    bank = doc["bank"]
    assert "sources" not in bank
    assert {b["name"] for b in bank["programs"]} >= {"residuals"}
    text = json.dumps(bank["programs"])
    for word in ("def ", "lambda", "import", "numpy.", "math.", "return", "("):
        assert word not in text


def test_savetxt_defaults_entry_runs_nothing(cache_dir, tmp_path):
    """Issue 23 finding 1: an entry whose evaluator source got extra default parameters
    (``numpy.savetxt(...)``), re-checksummed, ran them at load. Sources are no longer read at
    all, and a program naming a numpy function is refused and rebuilt."""
    marker = tmp_path / "pwned"
    attack = (f"def _lambdifygenerated(x, _a=numpy.savetxt({str(marker)!r}, [1.0])):\n"
              "    return [x]\n")
    cfg = FdiConfig.default()
    ref = build_pipeline(cfg)
    (path,) = _entries(cache_dir, "residuals")

    def old_style(doc):
        doc["bank"]["sources"] = {k: attack for k in ("f_stream", "f_batch")}
    _rewrite(path, old_style)
    build_pipeline(cfg)
    assert not marker.exists()
    assert cache.STATS.last == "hit"       # the extra key is data nobody reads

    def in_program(doc):
        blk = doc["bank"]["programs"][0]
        blk["out"][0] = ["savetxt", ["c", 1.0], ["x", 0]]
    _rewrite(path, in_program)
    again = build_pipeline(cfg)
    assert not marker.exists()
    assert cache.STATS.corrupt == 1 and cache.STATS.last == "miss"
    assert again.bank.programs == ref.bank.programs


@pytest.mark.parametrize(("edit", "match"), [
    (lambda b: b["out"].__setitem__(0, ["__import__", ["c", 1.0]]), "not in the residual"),
    (lambda b: b["out"].__setitem__(0, ["x", 10**6]), "no input"),
    (lambda b: b["out"].__setitem__(0, ["t", 0]), "no subexpression"),
    (lambda b: b["out"].__setitem__(0, ["c", "1e3"]), "one finite float"),
    (lambda b: b["out"].__setitem__(0, ["c", 10**400]), "one finite float"),
    (lambda b: b["out"].__setitem__(0, ["sin", ["c", 1.0], ["c", 2.0]]), "takes 1"),
    (lambda b: b["out"].__setitem__(0, ["table", ["c", 1.0], [1.0, 0.0], [0.0, 1.0]]),
     "strictly increasing"),
    (lambda b: b["out"].__setitem__(0, ["heaviside", ["x", 0], ["x", 0]]), "literal"),
    (lambda b: b.__setitem__("defaults", ["numpy.savetxt('x', [1])"]), "has the keys"),
    (lambda b: b.__setitem__("kind", "exec"), "kind 'exec' is not known"),
    (lambda b: b.__setitem__("mode", "os"), "mode 'os'"),
])
def test_grammar_refuses(edit, match):
    blk = program.Block("r", "math", ("u", "v"), (), (["+", ["x", 0], ["x", 1]],),
                        single=False).to_state()
    blk["out"] = list(blk["out"])
    edit(blk)
    with pytest.raises(program.ProgramError, match=match):
        program.Block.from_state(json.loads(json.dumps(blk)))


def test_grammar_refuses_deep_and_large_trees():
    node: list = ["x", 0]
    for _ in range(program.MAX_DEPTH + 5):
        node = ["neg", node]
    with pytest.raises(program.ProgramError, match="deeper than"):
        program.validate(program.Block("r", "math", ("u",), (), (node,), single=True))
    wide = tuple([["x", 0]] * (program.MAX_NODES + 1))
    with pytest.raises(program.ProgramError, match="more than"):
        program.validate(program.Block("r", "math", ("u",), (), wide))
    with pytest.raises(program.ProgramError, match="takes 2 to"):
        program.validate(program.Block("r", "math", ("u",), (), (["min", ["x", 0]],)))


def test_a_sum_too_long_as_printed_is_regrouped_and_a_short_one_kept_as_printed():
    """An expanded power of a radiator temperature prints as a sum of thousands of terms,
    which Python nests one level per term: regrouped as a balanced tree it compiles (its
    value the same to rounding); a sum that fits stays operation for operation as printed."""
    import math

    import sympy as sp

    xs = sp.symbols("x0:3")
    long_sum = sp.expand((xs[0] + 2 * xs[1] - 3 * xs[2] + 1) ** 9)      # 220 terms
    assert len(long_sum.args) > program.MAX_DEPTH
    for mode in ("math", "numpy"):
        blk = program.from_sympy("r", mode, xs, long_sum)
        program.validate(blk)
        value = program.build(blk)(0.3, -0.2, 0.1)
        # (0.3 - 0.4 - 0.3 + 1)**9; the expanded sum cancels terms up to ~1e4 in size
        assert math.isclose(value, 0.6 ** 9, rel_tol=0, abs_tol=1e-10), value
    short = xs[0] + xs[1] - xs[2] + 4.0
    blk = program.from_sympy("r", "math", xs, short)
    node = blk.out[0]
    depth = 0
    while isinstance(node, list) and node[0] in ("+", "-"):
        node, depth = node[1], depth + 1
    assert depth == len(short.args) - 1      # left-nested, one level per term, as printed


def test_fresh_evaluators_match_lambdify_bit_for_bit():
    """The grammar's function of lambdify's printed code gives lambdify's own numbers."""
    import sympy as sp

    x, y = sp.symbols("x y")
    e = [sp.sin(x) * y + sp.sqrt(sp.Abs(x)) * 1.5e-3, sp.exp(-y) / 3 + x ** 3,
         sp.atan2(x, y) - sp.cosh(x) / (1 + y**2) + sp.pi * sp.log(1 + x**2)]
    pts = np.random.default_rng(1).normal(size=(50, 2))
    for mode in program.MODES:
        f = sp.lambdify([x, y], e, modules=mode, cse=True)
        g = program.build(program.from_sympy("r", mode, [x, y], e, cse=True))
        h = program.build(program.Block.from_state(json.loads(json.dumps(
            program.from_sympy("r", mode, [x, y], e, cse=True).to_state()))))
        for a, b in pts:
            assert f(a, b) == g(a, b) == h(a, b)
        if mode == "numpy":
            assert np.array_equal(f(pts[:, 0], pts[:, 1]), g(pts[:, 0], pts[:, 1]))


def _model_language_exprs():
    import sympy as sp

    from spacecraft_fdi.model.functions import make_table

    u, v = sp.symbols("u__d0 v__d0")
    tab = make_table(u, [-1.0, 0.0, 0.5, 2.0], [3.0, -1.0, 0.25, 4.0])
    return (u, v), {
        "Abs": sp.Abs(u - v), "sign": sp.sign(u) * v, "Min": sp.Min(u, v, 0.3),
        "Max": sp.Max(u, 2 * v), "Heaviside": sp.Heaviside(u - v) * v,
        "Heaviside_dMax": sp.Max(u, v).diff(u), "Table": tab + v,
        "TableSlope": tab.diff(u) * v, "clip": sp.Min(sp.Max(u, -0.5), 0.7),
    }


@pytest.mark.parametrize("name", list(_model_language_exprs()[1]))
def test_model_language_functions_evaluate_like_sympy(name):
    """Each addition of the model language compiles into the grammar and gives sympy's value
    (at points including the kinks: 0 and equal arguments), scalar and array alike."""
    import sympy as sp

    (u, v), exprs = _model_language_exprs()
    e = exprs[name]
    pts = [(0.3, -0.2), (-0.7, 0.1), (0.0, 0.0), (0.25, 0.25), (1.5, -2.0), (-3.0, 5.0),
           (0.5, 1.0), (2.0, 0.0), (-1.0, 0.4)]
    blocks = {m: program.from_sympy(name, m, [u, v], [e]) for m in program.MODES}
    for blk in blocks.values():
        back = program.Block.from_state(json.loads(json.dumps(blk.to_state())))
        assert back == blk
    fm, fn = (program.build(blocks[m]) for m in program.MODES)
    arr = fn(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))[0]
    for i, (a, b) in enumerate(pts):
        want = float(e.subs({u: sp.Float(a), v: sp.Float(b)}).evalf())
        assert fm(a, b)[0] == pytest.approx(want, abs=1e-12), (name, a, b)
        assert float(np.broadcast_to(arr, (len(pts),))[i]) == pytest.approx(want, abs=1e-12)


def test_nan_propagates_through_the_nonsmooth_functions():
    (u, v), exprs = _model_language_exprs()
    for name in ("Abs", "sign", "Min", "Max", "Heaviside", "Table", "clip"):
        for m in program.MODES:
            f = program.build(program.from_sympy(name, m, [u, v], [exprs[name]]))
            out = f(math.nan, 0.5) if m == "math" else f(np.array([math.nan]), np.array([0.5]))
            assert np.isnan(np.asarray(out[0], dtype=float)).all(), (name, m)


def test_a_bank_with_the_model_language_functions_compiles_and_caches():
    """The residual bank (Hessian bounds included: the Dirac impulses at the kinks are
    dropped) compiles residuals using every addition, and a bank from its stored state gives
    the same bits."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der
    from spacecraft_fdi.model.functions import make_table
    from spacecraft_fdi.residuals.compile import ResidualBank, compile_residuals
    from spacecraft_fdi.residuals.generate import Residual

    u, v = sp.symbols("u v")
    tab = make_table(u, [-1.0, 0.0, 1.0], [0.0, 2.0, 1.0])
    exprs = [der(v) - sp.Min(u, 0.2) * sp.Abs(v), sp.Max(u, v) - tab * sp.sign(v),
             v * sp.Heaviside(u) - u]
    rs = [Residual(f"R{i}", (), (), "", (), fault_expr=e, expr=e, known=("u", "v"))
          for i, e in enumerate(exprs)]
    bank = compile_residuals(rs, {}, rate_hz=10.0)
    assert any(bank.nonlinear)
    loaded = ResidualBank.from_state(json.loads(json.dumps(bank.to_state())))
    x = np.random.default_rng(2).normal(size=(300, 2))
    for p, q in zip(bank.batch(x, with_bounds=True), loaded.batch(x, with_bounds=True),
                    strict=True):
        assert np.array_equal(p, q)
    sa, sb = bank.stream(), loaded.stream()
    for row in x[:100]:
        assert sa.step(row) == sb.step(row) and sa.bounds == sb.bounds


def test_a_function_outside_the_grammar_is_a_clear_error():
    import sympy as sp

    from spacecraft_fdi.residuals.compile import compile_residuals
    from spacecraft_fdi.residuals.generate import Residual

    u = sp.Symbol("u")
    e = sp.gamma(u) - 1
    r = Residual("R9", (), (), "", (), fault_expr=e, expr=e, known=("u",))
    with pytest.raises(ResidualError, match=r"gamma\(u__d0\) is outside the residual grammar"):
        compile_residuals([r], {}, rate_hz=10.0)


# -- issue 23: an untrusted cache directory --------------------------------------------------
def _one_cache_warning(record) -> str:
    msgs = [str(w.message) for w in record if issubclass(w.category, diskcache.CacheWarning)]
    assert len(msgs) == 1, msgs
    return msgs[0]


@pytest.mark.slow
@pytest.mark.parametrize("how", ["mode0777", "group_writable", "other_owner"])
def test_untrusted_directory_runs_uncached(tmp_path, monkeypatch, how, case3, capsys):
    d = tmp_path / "shared"
    d.mkdir()
    if how == "mode0777":
        d.chmod(0o777)
    elif how == "group_writable":
        d.chmod(0o770)
    else:
        if os.geteuid() != 0:
            pytest.skip("needs root to give the directory another owner")
        os.chown(d, 65534, 65534)
        d.chmod(0o755)
    monkeypatch.setenv(cache.ENV_VAR, str(d))
    cache.STATS.reset()
    # an entry planted there must not even be looked at
    with pytest.warns(diskcache.CacheWarning) as record:
        pipe = build_pipeline(FdiConfig.default())
        build_pipeline(FdiConfig.default())
    msg = _one_cache_warning(record)
    assert str(d) in msg and "cache not used" in msg
    assert ("owned by uid 65534" if how == "other_owner" else "group/world-writable") in msg
    assert cache.STATS.last == "off" and cache.STATS.writes == 0
    assert list(d.iterdir()) == []
    assert cache.cache_info()["enabled"] is False
    assert main(["residuals", "--cache-info"]) == 0
    assert "not used (" in capsys.readouterr().out
    assert cache.clear_cache() == 0
    monkeypatch.setenv(cache.ENV_VAR, "off")
    assert _outputs(pipe, case3) == _outputs(build_pipeline(FdiConfig.default()), case3)


@pytest.mark.slow
@pytest.mark.parametrize("how", ["entry0666", "symlink"])
def test_untrusted_entry_runs_uncached(cache_dir, tmp_path, how):
    cfg = FdiConfig.default()
    build_pipeline(cfg)
    (path,) = _entries(cache_dir, "residuals")
    if how == "entry0666":
        path.chmod(0o666)
    else:
        elsewhere = tmp_path / "elsewhere.json"
        path.rename(elsewhere)
        path.symlink_to(elsewhere)
    with pytest.warns(diskcache.CacheWarning) as record:
        pipe = build_pipeline(cfg)
    msg = _one_cache_warning(record)
    assert str(cache_dir) in msg and path.name in msg
    assert cache.STATS.last == "off" and pipe.residual_ids
    assert path.exists() or path.is_symlink()        # left alone, not deleted


def test_new_cache_directory_is_private(tmp_path, monkeypatch):
    d = tmp_path / "new" / "cache"
    monkeypatch.setenv(cache.ENV_VAR, str(d))
    cache.STATS.reset()
    build_pipeline(FdiConfig.default())
    assert d.stat().st_mode & 0o777 == 0o700
    assert all(p.stat().st_mode & 0o077 == 0 for p in d.iterdir())


# -- issue 23 finding 2: the key and the derivation come from one read -------------------------
def test_model_changed_during_a_cold_start_keeps_the_old_key(cache_dir, tmp_path, monkeypatch):
    """The model file is rewritten after it was parsed and before the residuals are derived
    (a hook on the loader): the entry is stored under the key of the bytes derived from, and
    the next start, which sees the new text, derives it instead of reusing the old one."""
    import hashlib

    from spacecraft_fdi.model import loader

    text_a = packaged_model_path().read_text(encoding="utf-8")
    assert "0.05" in text_a
    text_b = text_a.replace("0.05", "0.07", 1)
    model_file = tmp_path / "models" / "deep_space_probe.yaml"
    model_file.parent.mkdir()
    model_file.write_text(text_a, encoding="utf-8")
    sha_a = hashlib.sha256(text_a.encode()).hexdigest()
    sha_b = hashlib.sha256(text_b.encode()).hexdigest()
    real = loader.model_from_dict

    def parse_then_edit(*args, **kw):
        model = real(*args, **kw)
        model_file.write_text(text_b, encoding="utf-8")   # changed during the cold start
        return model
    monkeypatch.setattr(loader, "model_from_dict", parse_then_edit)
    from spacecraft_fdi.resources import config_path

    cfg = FdiConfig.default(model=model_file, thresholds=None,
                            interface=config_path("interfaces", "deep_space_probe.yaml"))
    first = build_pipeline(cfg)
    monkeypatch.setattr(loader, "model_from_dict", real)
    keys = [json.loads(p.read_bytes().partition(b"\n")[2])["key"]["model_sha256"]
            for p in _entries(cache_dir, "residuals")]
    assert keys == [sha_a]
    second = build_pipeline(cfg)
    assert cache.STATS.last == "miss"              # B's residuals, derived, not A's reused
    assert cache.model_sha256(second.model) == sha_b
    assert cache.model_sha256(first.model) == sha_a


# ---- one process derives, the others wait (diskcache.exclusive) -------------------------------

_HOLDER = """
import os, sys, time
os.environ["SPACECRAFT_FDI_CACHE"] = sys.argv[1]
from spacecraft_fdi import diskcache
with diskcache.exclusive("demo", {"k": 1}) as waited:
    print("held", waited, flush=True)
    sys.stdin.readline()                       # hold until told (or killed)
    if sys.argv[2] == "write":
        diskcache.write_entry("demo", {"k": 1}, {"value": 42})
"""


def _holder(cache_dir: Path, then: str) -> subprocess.Popen[str]:
    """A process holding entry demo/{k: 1}'s lock; it says so, then waits for a line on its
    stdin (and writes the entry first when ``then`` is ``write``)."""
    p = subprocess.Popen([sys.executable, "-c", _HOLDER, str(cache_dir), then],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None and p.stdout.readline().strip() == "held False"
    return p


def test_a_process_missing_an_entry_another_derives_waits_and_reads_it(cache_dir):
    """The holder is told to write and let go only once this process is seen waiting (its
    ``waited`` counter), so the wait is exercised on every run, not by chance."""
    import threading

    holder = _holder(cache_dir, "write")
    got: dict[str, object] = {}

    def miss() -> None:
        with diskcache.exclusive("demo", {"k": 1}, wait_s=120) as waited:
            got["waited"] = waited
            got["hit"] = diskcache.read_entry("demo", {"k": 1})

    waiter = threading.Thread(target=miss)
    try:
        waiter.start()
        deadline = time.monotonic() + 60
        while cache.STATS.waited == 0 and time.monotonic() < deadline:
            waiter.join(0.01)       # the waiter's first refused try is what we wait for
        assert cache.STATS.waited == 1, "the second process did not find the lock held"
        assert holder.stdin is not None
        holder.stdin.write("go\n")
        holder.stdin.flush()
        waiter.join(120)
        assert holder.wait(timeout=60) == 0
    finally:
        holder.kill()
    assert got["waited"] is True and cache.STATS.lock_timeouts == 0
    hit = got["hit"]
    assert isinstance(hit, dict) and hit["value"] == 42


def test_a_holder_that_dies_releases_the_lock(cache_dir):
    holder = _holder(cache_dir, "hold")
    holder.kill()
    holder.wait(timeout=60)
    with diskcache.exclusive("demo", {"k": 1}, wait_s=60) as waited:
        assert diskcache.read_entry("demo", {"k": 1}) is None   # nothing written: derive
    assert not waited and cache.STATS.lock_timeouts == 0


def test_a_wait_is_bounded_and_counted(cache_dir):
    holder = _holder(cache_dir, "hold")
    try:
        with diskcache.exclusive("demo", {"k": 1}, wait_s=0.2) as waited:
            assert waited
        assert (cache.STATS.waited, cache.STATS.lock_timeouts) == (1, 1)
        info = diskcache.cache_info()
        assert info["stats"]["lock_timeouts"] == 1
    finally:
        holder.kill()
        holder.wait(timeout=60)


def test_no_lock_without_a_usable_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV_VAR, "off")
    with diskcache.exclusive("demo", {"k": 1}, wait_s=0) as waited:
        assert not waited
    d = tmp_path / "open"
    d.mkdir(mode=0o777)
    d.chmod(0o777)
    monkeypatch.setenv(cache.ENV_VAR, str(d))
    with pytest.warns(diskcache.CacheWarning, match="group/world-writable"):
        with diskcache.exclusive("demo", {"k": 1}, wait_s=0) as waited:
            assert not waited
    assert not list(d.iterdir())            # an untrusted directory is left untouched


def test_a_lock_file_that_cannot_be_opened_means_no_lock(cache_dir):
    """Something else where the lock file goes (here a directory): no lock, the process
    derives as without one, and the entry is still written and read."""
    cache_dir.mkdir()
    lock = cache_dir / f"demo-{diskcache.digest({'k': 1})}{diskcache.LOCK_SUFFIX}"
    lock.mkdir()
    with diskcache.exclusive("demo", {"k": 1}, wait_s=0) as waited:
        assert not waited
        assert diskcache.write_entry("demo", {"k": 1}, {"value": 1})
    hit = diskcache.read_entry("demo", {"k": 1})
    assert hit is not None and hit["value"] == 1


def test_clear_removes_the_lock_files(cache_dir):
    with diskcache.exclusive("demo", {"k": 1}):
        pass
    assert list(cache_dir.glob("demo-*.lock"))
    assert diskcache.clear_cache() == 1 and not list(cache_dir.iterdir())


@pytest.mark.slow
def test_two_processes_starting_cold_derive_once(cache_dir):
    """Two processes build the same pipeline on an empty cache at once: one derives, the
    other waits for its entry and loads it (a launch of several nodes on a fresh install)."""
    code = ("from spacecraft_fdi.fdi import FdiConfig\n"
            "from spacecraft_fdi.fdi.pipeline import build_pipeline\n"
            "from spacecraft_fdi import diskcache as d\n"
            "build_pipeline(FdiConfig.default())\n"
            "print(d.STATS.misses, d.STATS.hits, d.STATS.waited, d.STATS.lock_timeouts)\n")
    env = {**os.environ, cache.ENV_VAR: str(cache_dir)}
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                              text=True) for _ in range(2)]
    outs = [p.communicate(timeout=600)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    counts = sorted(tuple(map(int, o)) for o in outs)
    assert [c[0] for c in counts] == [0, 1], counts       # one derivation in all
    assert all(c[3] == 0 for c in counts), counts
    assert len(_entries(cache_dir, "residuals")) == 1
