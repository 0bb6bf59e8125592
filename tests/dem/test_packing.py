"""Initial packings: non-overlapping, inside the box, reproducible, clear errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from dem.errors import DemInputError
from dem.packing import lattice_with_jitter, random_sequential_addition

LO, HI = np.zeros(3), np.array([0.02, 0.015, 0.03])


def _min_gap(pos, radii):
    """Smallest surface gap over all pairs (brute force, O(n^2)) [m]."""
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    gap = d - (radii[:, None] + radii[None, :])
    np.fill_diagonal(gap, np.inf)
    return gap.min()


def test_lattice_is_non_overlapping_inside_the_box_and_filled_from_the_bottom():
    r = 1e-3
    pos = lattice_with_jitter(LO, HI, r, n=300, jitter=0.3, seed=4)
    assert pos.shape == (300, 3)
    assert _min_gap(pos, np.full(300, r)) >= -1e-15
    assert np.all(pos - r >= LO - 1e-15) and np.all(pos + r <= HI + 1e-15)
    full = lattice_with_jitter(LO, HI, r, jitter=0.3, seed=4)
    counts = np.array([7, 5, 11])  # floor(L / (2 r (1 + jitter))) per axis
    assert full.shape[0] == counts.prod()
    spacing = 2 * r * 1.3
    offset = 0.5 * (HI - LO - (counts - 1) * spacing)
    index = np.round((pos - LO - offset) / spacing)
    layers = np.bincount(index[:, 2].astype(int))
    assert layers.tolist() == [35] * 8 + [20]  # filled from the bottom
    jitter = np.linalg.norm(pos - (LO + offset + index * spacing), axis=1)
    assert 0.2 * r < jitter.max() <= 0.3 * r * (1 + 1e-12)


def test_lattice_clearance_holds_across_periodic_faces():
    r, length = 1e-3, 2.2e-3 * 5
    pos = lattice_with_jitter((0, 0, 0), (length * (1 + 1e-9),) * 3, r, jitter=0.1, seed=2)
    d = pos[:, None, :] - pos[None, :, :]
    d -= length * np.round(d / length)  # minimum image on all axes
    dist = np.linalg.norm(d, axis=-1)
    np.fill_diagonal(dist, np.inf)
    assert dist.min() >= 2 * r * (1 - 1e-9)


def test_rsa_is_non_overlapping_inside_the_box_and_in_the_order_of_radii():
    radii = np.random.default_rng(0).uniform(0.5e-3, 1e-3, 400)
    pos = random_sequential_addition(LO, HI, radii, seed=1)
    assert pos.shape == (400, 3)
    assert _min_gap(pos, radii) >= 0.0
    assert np.all(pos - radii[:, None] >= LO) and np.all(pos + radii[:, None] <= HI)
    # the cell-binned test agrees with a k-d tree: no pair closer than 2 r_max overlaps
    pairs = cKDTree(pos).query_pairs(2e-3, output_type="ndarray")
    d = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
    assert np.all(d >= radii[pairs[:, 0]] + radii[pairs[:, 1]])
    assert pairs.shape[0] > 100  # a test that sees close neighbours


def test_same_seed_same_positions_other_seed_other_positions():
    radii = np.full(50, 1e-3)
    a = random_sequential_addition(LO, HI, radii, seed=7)
    assert np.array_equal(a, random_sequential_addition(LO, HI, radii, seed=7))
    assert not np.array_equal(a, random_sequential_addition(LO, HI, radii, seed=8))
    b = lattice_with_jitter(LO, HI, 1e-3, n=50, seed=7)
    assert np.array_equal(b, lattice_with_jitter(LO, HI, 1e-3, n=50, seed=7))
    assert not np.array_equal(b, lattice_with_jitter(LO, HI, 1e-3, n=50, seed=8))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"radius": -1e-3}, "radius=-0.001"),
    ({"radius": 1e-3, "jitter": 1.5}, "jitter=1.5"),
    ({"radius": 1e-3, "n": 0}, "n=0"),
    ({"radius": 1e-3, "n": 10_000}, "702 sites"),
    ({"radius": 1e-3, "lo": (0, 0, 1), "hi": (1, 1, 0)}, "must exceed"),
])
def test_lattice_bad_input(kwargs, match):
    args = {"lo": LO, "hi": HI, **kwargs}
    with pytest.raises(DemInputError, match=match):
        lattice_with_jitter(**args)


@pytest.mark.parametrize(("radii", "kwargs", "match"), [
    ([1e-3, -1e-3], {}, r"radii\[1\]"),
    ([], {}, "empty"),
    ([0.02], {}, "narrower"),
    (np.full(3000, 1e-3), {}, "saturates"),
    (np.full(10, 1e-3), {"max_attempts": 0}, "max_attempts=0"),
])
def test_rsa_bad_input(radii, kwargs, match):
    with pytest.raises(DemInputError, match=match):
        random_sequential_addition(LO, HI, radii, **kwargs)


def test_rsa_reports_a_box_it_cannot_fill():
    # fraction 0.44: below the quick refusal, above what random addition reaches
    n = int(0.44 * 0.02 * 0.015 * 0.03 / (4 / 3 * np.pi * 1e-9))
    with pytest.raises(DemInputError, match=r"placed \d+ of"):
        random_sequential_addition(LO, HI, np.full(n, 1e-3), max_attempts=200)
