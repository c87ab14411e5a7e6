# SPDX-License-Identifier: Apache-2.0
"""The on-disk residual cache (spacecraft_fdi/residuals/cache.py): same outputs with and
without it, no sympy/scipy on a warm start, invalidation, corrupt and unwritable caches."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import ConfigError, ResidualError
from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.batch import interleave, run_batch, run_streaming
from spacecraft_fdi.fdi.calibration import simulate_streams
from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs
from spacecraft_fdi.residuals import cache
from spacecraft_fdi.residuals.compile import FilterSpec, check_source, compile_source
from spacecraft_fdi.resources import packaged_model_path


@pytest.fixture
def cache_dir(tmp_path, monkeypatch) -> Path:
    d = tmp_path / "cache"
    monkeypatch.setenv(cache.ENV_VAR, str(d))
    monkeypatch.setattr(cache, "STATS", cache.CacheStats())
    return d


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
    assert warm.bank.sources == off.bank.sources
    ref = _outputs(off, case3)
    monkeypatch.setenv(cache.ENV_VAR, str(cache_dir))
    assert _outputs(warm, case3) == ref
    assert _outputs(cold, case3) == ref
    # the sympy objects are still there on demand (report, calibration)
    assert [r.id for r in warm.residuals] == list(warm.residual_ids)
    assert str(warm.residuals[0].expr) == str(off.residuals[0].expr)
    assert warm.long_horizon() == off.long_horizon()
    assert set(warm.sensor_residuals) == set(off.sensor_residuals)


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


def test_warm_start_imports_neither_sympy_nor_scipy(cache_dir):
    """Two fresh processes: the first fills the cache, the second builds a core from it."""
    code = ("import sys\n"
            "from spacecraft_fdi.fdi import FdiConfig, FdiCore\n"
            "from spacecraft_fdi.residuals import cache\n"
            "core = FdiCore(FdiConfig.default())\n"
            "print(cache.STATS.last, sorted(m for m in ('sympy', 'scipy', 'matplotlib')\n"
            "                               if m in sys.modules))\n")
    env = {**os.environ, cache.ENV_VAR: str(cache_dir)}
    outs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=120, check=True) for _ in range(2)]
    assert outs[0].stdout.split()[0] == "miss", outs[0].stderr
    assert outs[1].stdout.strip() == "hit []", outs[1].stderr


@pytest.mark.parametrize("damage", ["truncate", "flip", "empty", "bad_source", "bad_json"])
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
        if damage == "bad_source":
            src = doc["bank"]["sources"]["f_stream"]
            doc["bank"]["sources"]["f_stream"] = src.replace(
                "    x0 =", "    __import__('os').system('false')\n    x0 =", 1)
        else:
            doc["bank"]["ad"] = "not a matrix"
        body = json.dumps(doc).encode()
        path.write_bytes(hashlib.sha256(body).hexdigest().encode() + b"\n" + body)
    again = build_pipeline(cfg)
    assert cache.STATS.corrupt == 1 and cache.STATS.last == "miss"
    assert again.bank.sources == ref.bank.sources
    assert build_pipeline(cfg) is not None and cache.STATS.last == "hit"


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
    monkeypatch.setattr(cache, "STATS", cache.CacheStats())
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
    cache.derive_residuals(model, arrs, carried=list(model.known), **kw)
    with pytest.raises(ConfigError, match=r"residual ARR1 reads \['ux'\], which no stream"):
        cache.derive_residuals(cache.load_model_cached(None), arrs,
                               carried=[s for s in model.known if s != "ux"], **kw)
    assert cache.STATS.last == "hit"


@pytest.mark.parametrize(("source", "match"), [
    ("import os", "expected one function definition"),
    ("def f(x):\n    import os\n    return x", "Import is not allowed"),
    ("def f(x):\n    return x.__class__", "attribute x.__class__ is not allowed"),
    ("def f(x):\n    return open(x)", "unknown name open"),
    ("def f(x):\n    return [y for y in x]", "ListComp is not allowed"),
    ("def f(x):\n    return __builtins__", "name __builtins__ is not allowed"),
    ("def f(x:\n", "not Python source"),
    ("@g\ndef f(x):\n    return x", "decorated or annotated function"),
])
def test_generated_source_whitelist(source, match):
    with pytest.raises(ResidualError, match=match):
        check_source(source) if "open" not in source else compile_source(source, "math")


def test_compiled_source_matches_lambdify_bit_for_bit():
    import sympy as sp

    x, y = sp.symbols("x y")
    e = [sp.sin(x) * y + sp.sqrt(sp.Abs(x)) * 1.5e-3, sp.exp(-y) / 3 + x ** 3]
    from spacecraft_fdi.residuals.compile import _lambdify

    for modules in ("math", "numpy"):
        f = sp.lambdify([x, y], e, modules=modules, cse=True)
        g, _src = _lambdify([x, y], e, modules, cse=True)
        for a, b in np.random.default_rng(1).normal(size=(50, 2)):
            assert f(a, b) == g(a, b)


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
