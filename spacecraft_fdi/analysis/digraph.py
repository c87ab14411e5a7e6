# SPDX-License-Identifier: Apache-2.0
"""The paper's weighted directed graph G = (V, E, W) of a model (METHOD.md §1).

Vertices are the model's signals and faults (parameters are not vertices). Every equation ``Ck``
with left-hand side ``lhs`` adds one edge ``u -> lhs`` for each other signal or fault ``u`` in
its expression, keyed and weighted by the equation id. The graph is a
:class:`networkx.MultiDiGraph`, so two equations linking the same pair of vertices give two edges.

Vertex attribute ``class``: ``"unknown"``, ``"measured"``, ``"input"`` or ``"fault"``; attribute
``group``: the group of the equation computing it (``None`` for faults and for signals no
equation has as lhs). Edge attributes: ``equation`` (the weight, e.g. ``"C12"``) and ``group``.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> g = build_digraph(load_model().restrict("system"))
    >>> sorted(g.predecessors("wx"))
    ['hx', 'wy', 'wz']
    >>> g.nodes["g1"]["class"], [d["equation"] for _, _, d in g.in_edges("g1", data=True)]
    ('measured', ['C1', 'C1'])
"""

from __future__ import annotations

import networkx as nx

from spacecraft_fdi.model.model import Model

VERTEX_CLASSES: tuple[str, ...] = ("unknown", "measured", "input", "fault")
"""Values of the vertex attribute ``class``."""


def vertex_order(model: Model) -> tuple[str, ...]:
    """Signals in the order every analysis lists vertices: measured, unknown, inputs.

    This is the order of the paper's AR-node list (varpi1..3 before wx wy wz phi theta).
    """
    return model.measured + model.unknown + model.inputs


def build_digraph(model: Model) -> nx.MultiDiGraph:
    """Return G = (V, E, W) of ``model`` (restrict the model to a level first if needed).

    Every signal and fault of the model is a vertex, even one with no edge.
    """
    graph = nx.MultiDiGraph(name=model.name, level=model.level)
    lhs_group = {}
    for eq in model.equations:
        lhs_group.setdefault(eq.lhs, eq.group)
    for name in model.measured + model.unknown + model.inputs:
        graph.add_node(name, **{"class": model.signal_class(name), "group": lhs_group.get(name)})
    for name in model.faults:
        graph.add_node(name, **{"class": "fault", "group": None})
    order = {v: i for i, v in enumerate(vertex_order(model) + model.faults)}
    for eq in model.equations:
        for src in sorted(eq.rhs_vertices, key=lambda v: order.get(v, len(order))):
            graph.add_edge(src, eq.lhs, key=eq.id, equation=eq.id, group=eq.group)
    return graph
