# SPDX-License-Identifier: Apache-2.0
"""Structural analysis internals: bipartite structure, matchings, DM, MSO sets, causality.

The public entry points are in :mod:`spacecraft_fdi.analysis.structural`; these modules hold
the pieces (one concern each):

* :mod:`.graph` -- :class:`Structure`, the equations x unknowns graph of a model, with each
  derivative of an unknown as a differential constraint;
* :mod:`.dm` -- maximum matching and the Dulmage-Mendelsohn decomposition;
* :mod:`.mso` -- MSO enumeration (Krysander-Aslund-Nyberg with equivalence-class lumping,
  matroid-component decomposition and pruning);
* :mod:`.causality` -- whether an MSO yields a residual under derivative/integral/mixed causality.
"""

from __future__ import annotations

from spacecraft_fdi.analysis.structure.graph import Structure, structure_of

__all__ = ["Structure", "structure_of"]
