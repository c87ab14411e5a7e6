# SPDX-License-Identifier: Apache-2.0
"""Structural analysis against FDT on seeded random models and on composed models."""

from __future__ import annotations

import numpy as np
import pytest
from structural_oracle import fdt_isolable, fdt_model, fdt_msos, fdt_usable

from spacecraft_fdi.analysis.structural import (
    CAUSALITIES,
    find_msos,
    isolability_matrix,
    mso_arrs,
    structure_of,
)
from spacecraft_fdi.analysis.structure.causality import causal_plus
from spacecraft_fdi.analysis.structure.dm import dm_decomposition
from spacecraft_fdi.analysis.structure.graph import bits
from spacecraft_fdi.analysis.structure.samples import copies, random_model

SEEDS = range(300)
SWEEP_SEEDS = range(24)      # FDT's causality sweep is slow: fewer models


def _same_msos(model) -> tuple:
    s = structure_of(model)
    msos = find_msos(s)
    dm, names = fdt_model(model)
    mine = sorted(sorted(s.names(m.mask)) for m in msos)
    theirs = sorted(sorted(m) for m in fdt_msos(dm, names))
    assert mine == theirs, model.name
    return s, msos, dm, names


@pytest.mark.slow
def test_random_models_msos_isolability_detectability_equal_fdt():
    total = 0
    for seed in SEEDS:
        model = random_model(seed)
        _s, msos, dm, _names = _same_msos(model)
        total += len(msos)
        for c in CAUSALITIES:
            arrs = mso_arrs(msos, c)
            assert np.array_equal(isolability_matrix(arrs, model.faults),
                                  fdt_isolable(dm, c)), (model.name, c)
            detectable, _ = dm.DetectabilityAnalysis(causality=c)
            assert [f for f in model.faults if any(f in a.faults for a in arrs)] == \
                list(detectable), (model.name, c)
    assert total > 3000      # the models are not trivial


@pytest.mark.slow
def test_random_models_causality_equals_fdt_sweep():
    checked = {"der": 0, "int": 0}
    for seed in SWEEP_SEEDS:
        model = random_model(seed)
        s, msos, dm, names = _same_msos(model)
        for m in msos:
            for c in ("der", "int"):
                theirs = fdt_usable(dm, names, frozenset(s.names(m.mask)), c)
                assert m.causality[c] == theirs, (model.name, m.id, c)
                checked[c] += not theirs
    assert checked["der"] > 10 and checked["int"] > 10   # both verdicts occur


@pytest.mark.slow
def test_coupled_random_copies_equal_fdt():
    """Two random models coupled through one equation: the cut-unknown decomposition."""
    for seed in range(25):
        base = random_model(1000 + seed, n_unknown=5, n_equations=7)
        _same_msos(copies(base, 2, coupled=True))


@pytest.mark.slow
def test_causal_overdetermined_part_matches_the_msos():
    """causal_plus (sensor placement's fast test) gives the MSO-based isolability."""
    for seed in range(60):
        model = random_model(seed)
        s = structure_of(model)
        msos = find_msos(s)
        feq = [sum(1 << i for i, fm in enumerate(s.fault_mask) if fm >> j & 1)
               for j in range(len(s.faults))]
        for c in CAUSALITIES:
            want = isolability_matrix(mso_arrs(msos, c), model.faults)
            got = np.zeros_like(want)
            for j in range(len(s.faults)):
                plus = causal_plus(s.incidence, s.differential, s.all_equations & ~feq[j], c)
                for i in range(len(s.faults)):
                    got[i, j] = i != j and bool(feq[i] & plus)
            assert np.array_equal(got, want), (model.name, c)


def test_independent_copies_multiply_the_mso_count(packaged_model):
    system = packaged_model.restrict("system")
    for k in (1, 2, 3, 5):
        msos = find_msos(copies(system, k), with_causality=False)
        assert len(msos) == 55 * k
        for m in msos:
            suffixes = {e.rsplit("_", 1)[1] for e in m.equations}
            assert len(suffixes) == 1          # each MSO stays in one copy


def _is_mso(s, mask: int) -> bool:
    dm = dm_decomposition(s.incidence, mask)
    if dm.redundancy != 1 or dm.plus_equations != mask:
        return False
    return all(dm_decomposition(s.incidence, mask & ~(1 << e)).redundancy == 0
               for e in bits(mask))


@pytest.mark.slow
def test_coupled_packaged_pair_has_839_msos(packaged_model):
    """FDT finds 839 MSO sets for this pair (8-20 s, see bench/); each one is checked here."""
    model = copies(packaged_model.restrict("system"), 2, coupled=True)
    s = structure_of(model)
    msos = find_msos(s, with_causality=False)
    assert len(msos) == 839
    assert len({m.mask for m in msos}) == 839
    assert all(_is_mso(s, m.mask) for m in msos)
    through = [m for m in msos if "Ccouple" in m.equations]
    assert len(through) == 27 * 27


def test_random_model_is_seeded():
    a, b = random_model(5), random_model(5)
    assert [e.expr for e in a.equations] == [e.expr for e in b.equations]


def test_copies_rejects_bad_k(packaged_model):
    with pytest.raises(ValueError, match="k >= 2 when coupled"):
        copies(packaged_model, 1, coupled=True)
