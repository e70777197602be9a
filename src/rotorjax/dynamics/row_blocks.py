"""Products with a matrix whose zero entries are known when the model is built.

The folded run-up matrices (:mod:`rotorjax.dynamics.system`) are forward-mode
derivatives of the readable equations, so an entry that no equation couples is an exact
zero, and most are: of the 66 x 34 matrix that a rigid passenger-car step multiplies
with the state eight times, 412 entries are not zero (the rotor's stiffness and
gyroscopic blocks, the film inputs' two entries each). With XLA compiling the solver's
step loop as one kernel (docs/numerics.md, "Each loop one kernel") a product costs per
multiply-add, so the zeros are worth leaving out.

:class:`RowBlocks` is such a matrix's pattern: its rows in contiguous groups, each
group a dense block over the columns any of its rows uses (a group of zero rows is no
product at all). The product is then one small dense product per group over those
columns of the vector (slices of their runs), the groups' results concatenated: no
gather, no scatter, and the same sums as the dense product without its zero terms. The
groups are chosen by dynamic programming over the contiguous partitions of the rows
(the recurrence of segmented least squares, Kleinberg & Tardos, *Algorithm Design*,
2005, Sec. 6.3), minimising the multiply-adds plus :data:`GROUP_COST` per group for
the cost of a product and its slices (a run of zero rows counts one).

A pattern is static (hashable, part of a compiled program's structure), so it can only
be found where the matrix is concrete: :func:`rotorjax.build_system` finds them for the
system it returns, a sweep for the union over its members. Under a transform (a build
inside ``jit``, ``vmap`` or ``grad``) the pattern is the dense one, one group over every
column: the plain product.
"""

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

GROUP_COST = 64
"""Cost of one more group, in multiply-adds, in the choice of groups (a product, its
slices and a piece of the concatenation in the compiled step; with 16-256 the rigid
passenger-car matrix splits the same way)."""


def runs(index):
    """The static ``index`` (a slice or indices) as ``(start, stop)`` runs of consecutive
    indices, in its order."""
    if isinstance(index, slice):
        return [(index.start, index.stop)]
    index = np.asarray(index, dtype=int)
    if index.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(index) != 1) + 1
    return [(int(run[0]), int(run[-1]) + 1) for run in np.split(index, breaks)]


def take_runs(x, index, axis=0):
    """``x`` at the static ``index`` along ``axis``, as slices of its runs (one fused
    copy where a gather would be a separate, slower operation)."""
    pieces = [x[(slice(None),) * (axis % x.ndim) + (slice(a, b),)] for a, b in runs(index)]
    return pieces[0] if len(pieces) == 1 else jnp.concatenate(pieces, axis=axis)


def nonzero_pattern(matrix):
    """``matrix != 0`` (concrete), united over any leading axes (the members of a batch)."""
    nonzero = np.asarray(matrix) != 0
    return nonzero.reshape((-1,) + nonzero.shape[-2:]).any(axis=0)


class RowBlocks(NamedTuple):
    """The zero pattern of an ``(m, n)`` matrix as groups of contiguous rows: ``groups``
    holds ``(start, stop, columns)`` per group, ``columns`` the sorted columns that any of
    its rows uses (empty: zero rows)."""

    shape: tuple[int, int]
    groups: tuple[tuple[int, int, tuple[int, ...]], ...]

    @classmethod
    def dense(cls, shape):
        """One group of every row over every column: the plain product."""
        m, n = (int(s) for s in shape)
        return cls((m, n), ((0, m, tuple(range(n))),))

    @classmethod
    def of(cls, nonzero, group_cost=GROUP_COST):
        """The cheapest grouping of the rows of a boolean ``(m, n)`` pattern (module doc)."""
        nonzero = np.asarray(nonzero, dtype=bool)
        m, n = nonzero.shape
        best = np.zeros(m + 1)
        start_of = np.zeros(m + 1, dtype=int)
        for stop in range(1, m + 1):
            # widths[start]: the columns rows start .. stop - 1 use together
            widths = np.logical_or.accumulate(nonzero[stop - 1::-1], axis=0)[::-1].sum(axis=1)
            sizes = stop - np.arange(stop)
            costs = best[:stop] + np.where(widths > 0, sizes * widths + group_cost, 1.0)
            start_of[stop] = int(np.argmin(costs))
            best[stop] = costs[start_of[stop]]
        groups, stop = [], m
        while stop > 0:
            start = int(start_of[stop])
            columns = np.flatnonzero(nonzero[start:stop].any(axis=0))
            groups.append((start, stop, tuple(int(c) for c in columns)))
            stop = start
        return cls((int(m), int(n)), tuple(reversed(groups)))

    def covers(self, nonzero):
        """Whether every True entry of the boolean ``nonzero`` lies in a group's block."""
        allowed = np.zeros(self.shape, dtype=bool)
        for start, stop, columns in self.groups:
            allowed[start:stop, list(columns)] = True
        return np.asarray(nonzero).shape == self.shape and not np.any(nonzero & ~allowed)

    @property
    def multiply_adds(self):
        """Multiply-adds of one product (the dense product: ``m n``)."""
        return sum((stop - start) * len(columns) for start, stop, columns in self.groups)

    def blocks(self, matrix):
        """The groups' dense blocks of ``matrix`` (traceable; once per solve, outside the
        step loop): one ``(rows, columns)`` array per group that uses any column."""
        return tuple(take_runs(matrix[start:stop], columns, axis=1)
                     for start, stop, columns in self.groups if columns)

    def matvec(self, blocks, x):
        """``matrix @ x`` for a vector ``x`` from the :meth:`blocks` of ``matrix``."""
        pieces, taken = [], iter(blocks)
        for start, stop, columns in self.groups:
            if columns:
                pieces.append(next(taken) @ take_runs(x, columns))
            else:
                pieces.append(jnp.zeros(stop - start, x.dtype))
        return pieces[0] if len(pieces) == 1 else jnp.concatenate(pieces)
