# SPDX-License-Identifier: Apache-2.0
"""MSO search engines: the C extension and the pure-Python search find the same sets (and FDT's).

The default (``auto``) engine is the native one wherever it applies, so the FDT comparisons in
test_analysis_structural_random.py / test_analysis_structural_packaged.py exercise it; here the
Python search is held to the same sets, on the benchmark families too (bench/bench_structural.py).
"""

from __future__ import annotations

import random

import pytest
from structural_oracle import fdt_model, fdt_msos

from spacecraft_fdi import native as switch
from spacecraft_fdi.analysis.structure import mso
from spacecraft_fdi.analysis.structure.graph import structure_of
from spacecraft_fdi.analysis.structure.mso import (
    count_search_nodes,
    find_mso_masks,
    native_available,
)
from spacecraft_fdi.analysis.structure.samples import copies, random_model
from spacecraft_fdi.errors import AnalysisError, UnknownEngine

SPARSE = {"n_unknown": 12, "n_known": 5, "n_equations": 17, "n_faults": 6}   # bench family A
DENSE = {"n_unknown": 10, "n_known": 5, "n_equations": 20}                   # bench family B


def _both(incidence) -> list[int]:
    native = sorted(find_mso_masks(incidence, engine="native"))
    python = sorted(find_mso_masks(incidence, engine="python"))
    assert native == python
    assert len(set(native)) == len(native)
    return native


def test_the_extension_is_built():
    """./run installs with a C compiler: the benchmarked engine is the one the tests run."""
    assert native_available(), "spacecraft_fdi.analysis.structure._msoc was not built"


@pytest.mark.slow
def test_engines_agree_on_random_models():
    for seed in range(60):
        _both(structure_of(random_model(seed)).incidence)
    for seed in range(7000, 7025):
        _both(structure_of(random_model(seed, **SPARSE)).incidence)


@pytest.mark.slow
def test_engines_agree_with_fdt_on_dense_models():
    """Family B (thousands of MSO sets, many dead branches pruned): both engines equal FDT."""
    for seed in (7000, 7004):
        model = random_model(seed, **DENSE)
        s = structure_of(model)
        mine = sorted(sorted(s.names(m)) for m in _both(s.incidence))
        dm, names = fdt_model(model)
        assert mine == sorted(sorted(m) for m in fdt_msos(dm, names)), model.name


def test_engines_agree_on_composed_models(packaged_model):
    system = packaged_model.restrict("system")
    assert len(_both(structure_of(copies(system, 3)).incidence)) == 165
    assert len(_both(structure_of(copies(system, 2, coupled=True)).incidence)) == 839


def test_native_search_is_exercised_and_prunes():
    """Same search tree in both engines (one block, no cut): same node count."""
    full = structure_of(random_model(7004, **DENSE)).incidence
    plus = mso._plus(list(enumerate(full)))          # the search's input: a PSO set
    inc = mso._compress([vm for _, vm in plus])
    ids = list(range(len(inc)))
    native, n_nodes = mso._search(inc, 10**7, "native", ids, switch.built("mso"))
    python, p_nodes = mso._search(inc, 10**7, "python", ids, None)
    assert sorted(native) == sorted(python) and n_nodes == p_nodes
    assert n_nodes < len(native) * 2       # dead branches cut: about one node per MSO set


def test_limit_is_enforced_by_both_engines():
    inc = structure_of(random_model(7002, **DENSE)).incidence
    for engine in ("native", "python"):
        with pytest.raises(AnalysisError, match="more than 5 MSO sets"):
            find_mso_masks(inc, limit=5, engine=engine)


def test_unknown_engine_is_refused():
    with pytest.raises(UnknownEngine, match="MSO search: unknown engine 'fast'"):
        find_mso_masks([0b1, 0b1], engine="fast")
    with pytest.raises(UnknownEngine, match="MSO search: unknown engine 'gpu'"):
        count_search_nodes([0b1, 0b1], engine="gpu")


def test_native_refuses_blocks_over_64_equations():
    """One undecomposable PSO block of 65+ equations: auto would use Python; native refuses."""
    rng = random.Random(3)
    inc = [sum(1 << x for x in rng.sample(range(60), 4)) for _ in range(70)]
    with pytest.raises(AnalysisError, match=r"block of 6[5-9] equations exceeds 64"):
        find_mso_masks(inc, engine="native")


def test_extension_rejects_bad_arguments():
    c = switch.built("mso")
    with pytest.raises(ValueError, match=r"need 1\.\.64 equations, got 0"):
        c.search([], 10)
    with pytest.raises(ValueError, match="ids and incidence differ in length"):
        c.search([1, 1], 10, [0])
    with pytest.raises(ValueError, match=r"id 64 outside 0\.\.63"):
        c.search([1, 1], 10, [0, 64])
    with pytest.raises(TypeError, match="incidence must be a sequence"):
        c.search(5, 10)
    with pytest.raises(OverflowError):
        c.search([1 << 70, 1], 10)


def test_two_equations_one_unknown():
    assert find_mso_masks([0b1, 0b1], engine="native") == [0b11]
    assert find_mso_masks([0b1, 0b1], engine="python") == [0b11]
