"""Neighbour search: the cell grid and the Verlet lists, rebuilt on a displacement criterion.

Cells are at least ``2 r_max + skin`` wide, so every pair within
``r_i + r_j + skin`` lies in adjacent cells. Particles are binned by a
counting sort; the same sort gives the cell order used to renumber particles
for memory locality. Contact history survives rebuilds and renumbering: the
entries with non-zero history are extracted, renumbered and merged back by
partner id.
"""

from __future__ import annotations

import math

import numpy as np

from . import _kernels_neighbours as K
from ._arrays import DomainArrays, PairList, ParticleArrays, WallArrays, WallList
from .errors import DemInputError


def expected_list_length(packing_fraction: float, radius: float, skin: float) -> float:
    """Expected half-list entries per particle for uniformly placed monodisperse spheres.

    With number density ``n = phi / (4/3 pi r^3)`` and no correlation between
    positions, the number of partners within ``rc = 2 r + skin`` is
    ``n 4/3 pi rc^3``; a half list stores each pair once::

        entries = phi (rc / r)^3 / 2

    Parameters
    ----------
    packing_fraction : float [-]
    radius, skin : float [m]

    Notes
    -----
    Dense packings are correlated (contacts pile up at ``2r``), so there the
    measured count exceeds this estimate; it is exact for uncorrelated
    positions (a dilute gas).
    """
    rc = 2.0 * radius + skin
    return 0.5 * packing_fraction * (rc / radius) ** 3


def expected_cell_checks(packing_fraction: float, radius: float, cell_edge: float) -> float:
    """Expected distance checks per particle during a list build (27 cells, half kept).

    ``27 n a^3 / 2`` candidates with ``j > i``, ``a`` the cell edge and ``n``
    the number density, for uncorrelated positions.
    """
    n = packing_fraction / (4.0 / 3.0 * math.pi * radius**3)
    return 0.5 * 27.0 * n * cell_edge**3


class NeighbourLists:
    """Owns the cell grid, the particle-pair list and the particle-wall list.

    Parameters
    ----------
    n : int
        Number of particles.
    n_walls : int
        Number of plane walls.
    with_rolling : bool
        Whether the contact law keeps a rolling history (EPSD).
    """

    def __init__(self, n: int, n_walls: int, with_rolling: bool):
        self.n = n
        self.with_rolling = with_rolling
        cap = max(16, 8 * n)
        self.pairs = self._alloc_pairs(cap)
        wcap = max(16, n if n_walls else 16)
        self.walls = self._alloc_walls(wcap)
        self.cell_of = np.zeros(n, dtype=np.int64)
        self.cell_order = np.zeros(n, dtype=np.int64)
        self.cell_start = np.zeros(2, dtype=np.int64)
        self.cursor = np.zeros(1, dtype=np.int64)
        self.bucket_start = np.zeros(n + 1, dtype=np.int64)
        self.wide = np.zeros((n, 12), dtype=np.int32)  # rows of the one-pass scan
        self.counts = np.zeros(n, dtype=np.int64)
        self._compact_cap = 0
        self._grow_compact(max(16, n))
        self.n_builds = 0
        self.grid_shape = (1, 1, 1)
        self.cell_edge = np.ones(3)

    # --- storage -----------------------------------------------------------------
    def _alloc_pairs(self, cap: int) -> PairList:
        return PairList(
            start=np.zeros(self.n + 1, dtype=np.int64),
            nbr=np.zeros(cap, dtype=np.int32),
            hist=np.zeros((cap, 3)),
            roll=np.zeros((cap if self.with_rolling else 0, 3)),
        )

    def _alloc_walls(self, cap: int) -> WallList:
        return WallList(
            start=np.zeros(self.n + 1, dtype=np.int64),
            cols=np.zeros(cap, dtype=np.int32),
            hist=np.zeros((cap, 3)),
            roll=np.zeros((cap if self.with_rolling else 0, 3)),
        )

    def _grow_compact(self, cap: int) -> None:
        self._compact_cap = cap
        self.c_i = np.zeros(cap, dtype=np.int32)
        self.c_j = np.zeros(cap, dtype=np.int32)
        self.c_h = np.zeros((cap, 3))
        self.c_r = np.zeros((cap if self.with_rolling else 0, 3))
        self.bucket_order = np.zeros(cap, dtype=np.int64)

    @property
    def n_pairs(self) -> int:
        """Entries in the pair list."""
        return int(self.pairs.start[-1])

    @property
    def n_wall_entries(self) -> int:
        """Entries in the particle-wall list."""
        return int(self.walls.start[-1])

    def nbytes(self) -> int:
        """Memory held by the lists and work arrays [bytes]."""
        arrays = [*self.pairs, *self.walls, self.cell_of, self.cell_order, self.cell_start,
                  self.cursor, self.bucket_start, self.c_i, self.c_j, self.c_h, self.c_r,
                  self.bucket_order, self.wide, self.counts]
        return int(sum(a.nbytes for a in arrays))

    # --- history -----------------------------------------------------------------
    def _extract(self, lst) -> int:
        cols = lst.nbr if isinstance(lst, PairList) else lst.cols
        while True:
            count = K.extract_history(lst.start, cols, lst.hist, lst.roll,
                                      self.c_i, self.c_j, self.c_h, self.c_r)
            if count <= self._compact_cap:
                return count
            # only entries with history are copied: size the buffers to them
            self._grow_compact(int(count * 1.25) + 16)

    def _restore(self, lst, count: int, new_index: np.ndarray, symmetric: bool) -> None:
        cols = lst.nbr if isinstance(lst, PairList) else lst.cols
        K.restore_history(lst.start, cols, lst.hist, lst.roll, self.c_i, self.c_j, self.c_h,
                          self.c_r, count, new_index, symmetric, self.bucket_start,
                          self.bucket_order)

    # --- grid --------------------------------------------------------------------
    def _grid(self, x: np.ndarray, dom: DomainArrays, cutoff: float):
        lo = np.empty(3)
        edge = np.empty(3)
        ncell = np.empty(3, dtype=np.int64)
        for a in range(3):
            if dom.periodic[a]:
                lo[a] = dom.lo[a]
                length = dom.length[a]
            else:
                xmin = float(x[:, a].min())
                xmax = float(x[:, a].max())
                lo[a] = xmin - 1e-9 * max(1.0, abs(xmin))
                length = max(xmax - lo[a], cutoff) * (1.0 + 1e-12)
            ncell[a] = max(1, int(length // cutoff))
            edge[a] = length / ncell[a]
        # keep the grid memory proportional to the particle count
        limit = max(27, 4 * self.n)
        while int(np.prod(ncell)) > limit:
            a = int(np.argmax(ncell))
            ncell[a] = max(1, ncell[a] // 2)
            span = (dom.length[a] if dom.periodic[a] else
                    max(float(x[:, a].max()) - lo[a], cutoff) * (1.0 + 1e-12))
            edge[a] = span / ncell[a]
        ncells = int(np.prod(ncell))
        if self.cell_start.size < ncells + 1:
            self.cell_start = np.zeros(ncells + 1, dtype=np.int64)
            self.cursor = np.zeros(ncells, dtype=np.int64)
        self.grid_shape = tuple(int(c) for c in ncell)
        self.cell_edge = edge
        return lo, 1.0 / edge, ncell

    def bin(self, x: np.ndarray, dom: DomainArrays, cutoff: float):
        """Sort particles into cells; returns (lo, inv_cell, ncell)."""
        lo, inv_cell, ncell = self._grid(x, dom, cutoff)
        ncells = int(np.prod(ncell))
        K.bin_particles(x, lo, inv_cell, ncell, self.cell_of, self.cell_start[: ncells + 1],
                        self.cursor[:ncells], self.cell_order)
        return lo, inv_cell, ncell

    # --- rebuild -----------------------------------------------------------------
    def rebuild(self, p: ParticleArrays, walls: WallArrays, dom: DomainArrays, skin: float,
                reorder: bool, permute) -> np.ndarray | None:
        """Rebuild both lists at the current positions, keeping contact history.

        Parameters
        ----------
        reorder : bool
            Renumber particles in cell order first (memory locality).
        permute : callable
            ``permute(perm)`` reorders every per-particle array of the owner so
            that new particle ``k`` is old particle ``perm[k]``; it must return
            the new :class:`ParticleArrays`.

        Returns
        -------
        perm : (n,) int64 or None
            The renumbering applied, if any.
        """
        n_pair_hist = self._extract(self.pairs)
        c_pairs = (self.c_i[:n_pair_hist].copy(), self.c_j[:n_pair_hist].copy(),
                   self.c_h[:n_pair_hist].copy(),
                   self.c_r[:n_pair_hist].copy() if self.with_rolling else self.c_r)
        n_wall_hist = self._extract(self.walls)
        K.wrap_periodic(p.x, p.image, dom.lo, dom.length, dom.periodic)
        cutoff = 2.0 * float(p.radius.max()) + skin
        lo, inv_cell, ncell = self.bin(p.x, dom, cutoff)
        perm = None
        new_index = np.arange(self.n, dtype=np.int64)
        if reorder:
            perm = self.cell_order.copy()
            p = permute(perm)
            new_index[perm] = np.arange(self.n, dtype=np.int64)
            lo, inv_cell, ncell = self.bin(p.x, dom, cutoff)
        # the pair list: one scan into fixed-width rows, then compaction
        fixed = ~p.free
        while True:
            longest = K.scan_pairs(p.x, p.radius, fixed, dom.length, dom.half, dom.periodic,
                                   ncell, self.cell_of, self.cell_start, self.cell_order, skin,
                                   self.wide, self.counts)
            if longest <= self.wide.shape[1]:
                break
            self.wide = np.zeros((self.n, int(longest * 1.25) + 4), dtype=np.int32)
        total = K.pair_offsets(self.counts, self.pairs.start)
        # grow when full; shrink when far too large (the first guess is 8 per particle)
        if total > self.pairs.nbr.size or self.pairs.nbr.size > 2 * total + 4096:
            start = self.pairs.start
            self.pairs = self._alloc_pairs(int(total * 1.5) + 16)
            self.pairs.start[:] = start
        K.compact_pairs(self.wide, self.counts, self.pairs.start, self.pairs.nbr)
        # the wall list (restore its history first: the compact arrays are reused)
        while True:
            total = K.build_plane_wall_list(p.x, p.radius, ~p.free, walls.point, walls.normal,
                                            skin, self.walls.start, self.walls.cols)
            if total <= self.walls.cols.size:
                break
            self.walls = self._alloc_walls(int(total * 1.3) + 16)
        self._restore(self.walls, n_wall_hist, new_index, symmetric=False)
        ci, cj, ch, cr = c_pairs
        self.c_i[:n_pair_hist] = ci
        self.c_j[:n_pair_hist] = cj
        self.c_h[:n_pair_hist] = ch
        if self.with_rolling:
            self.c_r[:n_pair_hist] = cr
        self._restore(self.pairs, n_pair_hist, new_index, symmetric=True)
        p.x_ref[:] = p.x
        walls.moved[:] = 0.0
        self.n_builds += 1
        return perm


def check_domain(dom: DomainArrays, r_max: float, skin: float) -> None:
    """Periodic lengths must be at least twice the search cut-off (minimum image)."""
    cutoff = 2.0 * r_max + skin
    for a in range(3):
        if dom.periodic[a] and dom.length[a] < 2.0 * cutoff:
            raise DemInputError(
                f"periodic length {dom.length[a]:g} m on axis {a} is below twice the search "
                f"cut-off 2 * (2 r_max + skin) = {2 * cutoff:g} m; enlarge the box"
            )
