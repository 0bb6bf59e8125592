"""Verification records against theory and published values (validation.md section 6)."""

import math

import numpy as np
import pytest

from fluid import verification as V

KEYS = {"case", "metric", "value", "reference", "rel_error", "tolerance", "passed",
        "wall_time_s", "params"}

pytestmark = pytest.mark.verification


def _check(records):
    assert records
    for r in records:
        assert set(r) == KEYS
        assert r["passed"] == (r["rel_error"] <= r["tolerance"])
        assert r["passed"], r
    return records


def test_poiseuille_trt_exact_and_bgk_offset():
    """TRT 3/16: exact to round-off (tol 1e-9) for tau 0.6, 0.8, 1.5; BGK: the slip
    offset (16 Lambda - 3)/12 to 1e-6 (validation.md 6.1 table)."""
    recs = _check(V.case_poiseuille())
    trt = [r for r in recs if r["case"] == "poiseuille_trt"]
    assert len(trt) == 3 and max(r["value"] for r in trt) < 1e-10
    bgk = {round(r["params"]["tau"], 4): r["value"] for r in recs if r["case"] == "poiseuille_bgk"}
    assert bgk[0.8] == pytest.approx(-0.13, abs=1e-8)
    assert bgk[1.5] == pytest.approx(1.0833333, abs=1e-6)


def test_pressure_driven_poiseuille():
    _check(V.case_poiseuille_pressure())


def test_couette_exact():
    recs = _check(V.case_couette())
    assert max(r["value"] for r in recs) < 1e-10


def test_momentum_balance_and_mass_conservation():
    _check(V.case_momentum_balance())
    _check(V.case_mass_conservation(n=16, n_steps=1000))


def test_taylor_green_second_order():
    """nu_eff errors as validation.md 6.3 (2.2 %, 0.53 %, 0.13 %) and fitted order 2 +- 0.2."""
    recs = _check(V.case_taylor_green())
    orders = [r["value"] for r in recs if "order" in r["metric"]]
    assert all(1.8 < o < 2.2 for o in orders)
    n16 = next(r for r in recs if r["metric"] == "effective viscosity, N=16")
    assert n16["value"] == pytest.approx(0.10216, abs=2e-4)


def test_schaefer_turek_cylinder_coarse():
    """2D-1 at 10 cells per diameter: c_D within 3 %, c_L within 40 % of John & Matthies."""
    recs = _check(V.case_cylinder(resolutions=(10,)))
    cd = next(r for r in recs if "c_D" in r["metric"])
    assert cd["value"] == pytest.approx(V.CD_REF, rel=0.03)


def test_near_half_never_silent():
    """Close to tau = 1/2 a run either stays finite (then accurate to 10 % at tau = 0.52)
    or stops with a DivergenceError; it never returns NaN."""
    recs = V.case_near_half(taus=(0.501, 0.52), collisions=(("bgk", 0.0), ("trt", 3 / 16)),
                            n=32, n_steps=1500)
    assert len(recs) == 8
    for r in recs:
        assert set(r) == KEYS
        assert math.isfinite(r["value"])
        if not r["params"]["stable"]:
            assert r["passed"] and r["params"]["diverged_at_step"] > 0
    at_052 = [r for r in recs if r["params"]["tau"] == 0.52]
    assert all(r["params"]["stable"] and r["passed"] for r in at_052)


def test_sweep_writes_csv_and_png(tmp_path):
    paths = V.sweep(tmp_path, ns=(8, 16), cylinder=())
    assert [p.suffix for p in paths] == [".csv", ".png"]
    rows = np.genfromtxt(paths[0], delimiter=",", names=True, dtype=None, encoding="ascii")
    assert len(rows) == 2 and rows["rel_error"][1] < rows["rel_error"][0]


def test_cases_take_only_defaulted_keywords():
    import inspect

    for fn in V.CASES.values():
        for p in inspect.signature(fn).parameters.values():
            assert p.default is not inspect.Parameter.empty
