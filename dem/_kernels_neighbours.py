"""Neighbour search kernels: cell binning by counting sort, Verlet lists, history carry-over.

The pair list is a half list in CSR form: row ``i`` holds the partners
``j > i`` within ``r_i + r_j + skin``, sorted ascending, so every loop over
it has a fixed order whatever the number of threads. Wall lists use the same
CSR form with wall ids as columns.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._config import HOT, PARALLEL


@njit(**HOT)
def wrap_periodic(x, image, lo, length, periodic):
    """Map positions into ``[lo, lo + length)`` on periodic axes, counting images."""
    for i in range(x.shape[0]):
        for a in range(3):
            if periodic[a]:
                while x[i, a] < lo[a]:
                    x[i, a] += length[a]
                    image[i, a] -= 1
                while x[i, a] >= lo[a] + length[a]:
                    x[i, a] -= length[a]
                    image[i, a] += 1


@njit(**HOT)
def separation(x, i, j, dom):
    """``x_i - x_j`` [m] as three floats, minimum image on the periodic axes of ``dom``.

    For the diagnostics and output kernels; the hot pair loops keep their own
    inlined copy of these lines (measured faster there).
    """
    d0 = x[i, 0] - x[j, 0]
    d1 = x[i, 1] - x[j, 1]
    d2 = x[i, 2] - x[j, 2]
    if dom.periodic[0]:
        if d0 > dom.half[0]:
            d0 -= dom.length[0]
        elif d0 < -dom.half[0]:
            d0 += dom.length[0]
    if dom.periodic[1]:
        if d1 > dom.half[1]:
            d1 -= dom.length[1]
        elif d1 < -dom.half[1]:
            d1 += dom.length[1]
    if dom.periodic[2]:
        if d2 > dom.half[2]:
            d2 -= dom.length[2]
        elif d2 < -dom.half[2]:
            d2 += dom.length[2]
    return d0, d1, d2


@njit(**HOT)
def bin_particles(x, lo, inv_cell, ncell, cell_of, cell_start, cursor, cell_order):
    """Counting sort of particles into cells.

    Parameters
    ----------
    x : (n, 3) float64 [m]
    lo, inv_cell : (3,) float64
        Grid origin [m] and inverse cell edge [1/m].
    ncell : (3,) int64
        Cells per axis.
    cell_of : (n,) int64, out
        Linear cell index of each particle.
    cell_start : (n_cells + 1,) int64, out
        CSR offsets into ``cell_order``.
    cursor : (n_cells,) int64
        Work array.
    cell_order : (n,) int64, out
        Particle ids sorted by cell, ascending id within a cell.
    """
    n = x.shape[0]
    ncells = ncell[0] * ncell[1] * ncell[2]
    cell_start[:] = 0
    for i in range(n):
        c = np.int64(0)
        for a in range(3):
            ca = np.int64((x[i, a] - lo[a]) * inv_cell[a])
            if ca < 0:
                ca = 0
            elif ca >= ncell[a]:
                ca = ncell[a] - 1
            c = c * ncell[a] + ca
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(ncells):
        cell_start[c + 1] += cell_start[c]
        cursor[c] = cell_start[c]
    for i in range(n):
        c = cell_of[i]
        cell_order[cursor[c]] = i
        cursor[c] += 1


@njit(**HOT)
def _axis_range(nc, periodic):
    if periodic:
        if nc >= 3:
            return -1, 1
        if nc == 2:
            return 0, 1
        return 0, 0
    return -1, 1


@njit(**HOT)
def _scan_row(i, x, radius, fixed, length, half, periodic, ncell, cell_of, cell_start,
              cell_order, skin, out, limit):
    """Write the partners j > i of particle i into ``out[i, :limit]``; return their count.

    The count may exceed ``limit`` (then the caller retries with a wider ``out``).
    """
    c = cell_of[i]
    cz = c % ncell[2]
    cy = (c // ncell[2]) % ncell[1]
    cx = c // (ncell[1] * ncell[2])
    xi0 = x[i, 0]
    xi1 = x[i, 1]
    xi2 = x[i, 2]
    ri = radius[i]
    fi = fixed[i]
    count = 0
    lx, hx = _axis_range(ncell[0], periodic[0])
    ly, hy = _axis_range(ncell[1], periodic[1])
    lz, hz = _axis_range(ncell[2], periodic[2])
    for ox in range(lx, hx + 1):
        ax = cx + ox
        if periodic[0]:
            ax %= ncell[0]
        elif ax < 0 or ax >= ncell[0]:
            continue
        for oy in range(ly, hy + 1):
            ay = cy + oy
            if periodic[1]:
                ay %= ncell[1]
            elif ay < 0 or ay >= ncell[1]:
                continue
            for oz in range(lz, hz + 1):
                az = cz + oz
                if periodic[2]:
                    az %= ncell[2]
                elif az < 0 or az >= ncell[2]:
                    continue
                cc = (ax * ncell[1] + ay) * ncell[2] + az
                for q in range(cell_start[cc], cell_start[cc + 1]):
                    j = cell_order[q]
                    if j <= i or (fi and fixed[j]):
                        continue
                    d0 = xi0 - x[j, 0]
                    d1 = xi1 - x[j, 1]
                    d2 = xi2 - x[j, 2]
                    if periodic[0]:
                        if d0 > half[0]:
                            d0 -= length[0]
                        elif d0 < -half[0]:
                            d0 += length[0]
                    if periodic[1]:
                        if d1 > half[1]:
                            d1 -= length[1]
                        elif d1 < -half[1]:
                            d1 += length[1]
                    if periodic[2]:
                        if d2 > half[2]:
                            d2 -= length[2]
                        elif d2 < -half[2]:
                            d2 += length[2]
                    cut = ri + radius[j] + skin
                    if d0 * d0 + d1 * d1 + d2 * d2 < cut * cut:
                        if count < limit:
                            out[i, count] = j
                        count += 1
    return count


@njit(**PARALLEL)
def scan_pairs(x, radius, fixed, length, half, periodic, ncell, cell_of, cell_start, cell_order,
               skin, wide, counts):
    """One pass of the cell search: partners j > i of every i into ``wide[i]``.

    Returns the longest row; if it exceeds ``wide.shape[1]`` the rows are
    truncated and the caller must widen ``wide`` and scan again.
    """
    n = x.shape[0]
    limit = wide.shape[1]
    longest = 0
    for i in prange(n):
        c = _scan_row(i, x, radius, fixed, length, half, periodic, ncell, cell_of, cell_start,
                      cell_order, skin, wide, limit)
        counts[i] = c
        longest = max(longest, c)
    return longest


@njit(**HOT)
def pair_offsets(counts, start):
    """CSR offsets from row counts; returns the number of entries."""
    n = counts.size
    start[0] = 0
    for i in range(n):
        start[i + 1] = start[i] + counts[i]
    return start[n]


@njit(**PARALLEL)
def compact_pairs(wide, counts, start, nbr):
    """Copy each row of ``wide`` into the CSR list ``nbr``, sorted ascending."""
    for i in prange(counts.size):
        a = start[i]
        m = counts[i]
        for q in range(m):
            v = wide[i, q]
            p = a + q - 1
            # insertion sort while copying: rows are short
            while p >= a and nbr[p] > v:
                nbr[p + 1] = nbr[p]
                p -= 1
            nbr[p + 1] = v


@njit(**HOT)
def build_plane_wall_list(x, radius, fixed, wall_point, wall_normal, skin, start, widx):
    """Candidate particle-plane contacts within ``radius + skin`` (CSR by particle).

    Returns the number of entries (the caller grows ``widx`` when it exceeds its size).
    """
    n = x.shape[0]
    nw = wall_point.shape[0]
    start[0] = 0
    total = 0
    for i in range(n):
        if not fixed[i]:
            for w in range(nw):
                s = ((x[i, 0] - wall_point[w, 0]) * wall_normal[w, 0]
                     + (x[i, 1] - wall_point[w, 1]) * wall_normal[w, 1]
                     + (x[i, 2] - wall_point[w, 2]) * wall_normal[w, 2])
                if s < radius[i] + skin:
                    if total < widx.size:
                        widx[total] = w
                    total += 1
        start[i + 1] = total
    return total


@njit(**HOT)
def extract_history(start, cols, hist, roll, out_i, out_j, out_h, out_r):
    """Copy the entries with non-zero history into compact arrays; return their count.

    Entries beyond the size of ``out_i`` are counted but not written (the
    caller grows the arrays and calls again).
    """
    n = start.size - 1
    use_roll = roll.shape[0] > 0
    cap = out_i.size
    c = 0
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            nz = hist[k, 0] != 0.0 or hist[k, 1] != 0.0 or hist[k, 2] != 0.0
            if use_roll:
                nz = nz or roll[k, 0] != 0.0 or roll[k, 1] != 0.0 or roll[k, 2] != 0.0
            if nz:
                if c < cap:
                    out_i[c] = i
                    out_j[c] = cols[k]
                    for a in range(3):
                        out_h[c, a] = hist[k, a]
                        if use_roll:
                            out_r[c, a] = roll[k, a]
                c += 1
    return c


@njit(**HOT)
def restore_history(start, cols, hist, roll, old_i, old_j, old_h, old_r, count, new_index,
                    symmetric, bucket_start, bucket_order):
    """Put extracted history back into a rebuilt list.

    ``new_index[old]`` maps particle ids through a reordering (identity when
    none). For particle pairs (``symmetric``) an entry whose ends swap order
    gets its history negated: it is the force on the lower id.
    """
    n = start.size - 1
    use_roll = roll.shape[0] > 0
    for k in range(start[n]):
        for a in range(3):
            hist[k, a] = 0.0
            if use_roll:
                roll[k, a] = 0.0
    for c in range(count):
        a = new_index[old_i[c]]
        b = new_index[old_j[c]] if symmetric else old_j[c]
        if symmetric and a > b:
            a, b = b, a
            for q in range(3):
                old_h[c, q] = -old_h[c, q]
                if use_roll:
                    old_r[c, q] = -old_r[c, q]
        old_i[c] = a
        old_j[c] = b
    bucket_start[:] = 0
    for c in range(count):
        bucket_start[old_i[c] + 1] += 1
    for i in range(n):
        bucket_start[i + 1] += bucket_start[i]
    for c in range(count):
        a = old_i[c]
        bucket_order[bucket_start[a]] = c
        bucket_start[a] += 1
    # bucket_start now holds the end of each bucket; bucket i is [end(i-1), end(i))
    lo = 0
    for i in range(n):
        hi = bucket_start[i]
        if hi > lo:
            for k in range(start[i], start[i + 1]):
                col = cols[k]
                for q in range(lo, hi):
                    c = bucket_order[q]
                    if old_j[c] == col:
                        for a in range(3):
                            hist[k, a] = old_h[c, a]
                            if use_roll:
                                roll[k, a] = old_r[c, a]
                        break
        lo = hi


@njit(**HOT)
def build_transposed(start, nbr, t_start, t_entry, cursor):
    """For every particle j, the list entries whose partner is j, in increasing row order."""
    n = start.size - 1
    t_start[:] = 0
    for k in range(start[n]):
        t_start[nbr[k] + 1] += 1
    for j in range(n):
        t_start[j + 1] += t_start[j]
        cursor[j] = t_start[j]
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            t_entry[cursor[j]] = k
            cursor[j] += 1
