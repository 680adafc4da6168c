"""The semantic reference of :func:`context_discovery.learning.levels.propagate_units`
(the pure-Python rounds it was first written as), for checking a faster one."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def propagate_units_reference(counts: sp.csr_array, units: np.ndarray) -> np.ndarray:
    """Each node with unit -1 takes the unit of its strongest neighbour with a
    unit in ``C + C^T`` (ties: the smaller unit), in synchronous rounds; nodes
    cut off from every such node get the unit held by most nodes."""
    sym = sp.csr_array(counts + counts.T).tocsr()
    units = units.copy()
    while True:
        todo = np.flatnonzero(units < 0)
        if todo.size == 0:
            break
        sub = sym[todo].tocoo()
        nb_units = units[sub.col]
        ok = nb_units >= 0
        if not ok.any():
            break
        rows, vals, labs = sub.row[ok], sub.data[ok], nb_units[ok]
        order = np.lexsort((labs, -vals, rows))
        rows, labs = rows[order], labs[order]
        first = np.r_[True, rows[1:] != rows[:-1]]
        units[todo[rows[first]]] = labs[first]
    if (units < 0).any():
        biggest = np.bincount(units[units >= 0]).argmax() if (units >= 0).any() else 0
        units[units < 0] = biggest
    return units
