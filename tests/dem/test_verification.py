"""Every DEM verification case passes its stated tolerance (dem/verification.py)."""

import pytest

from dem import verification


@pytest.mark.verification
@pytest.mark.parametrize("name", sorted(verification.CASES))
def test_case(name):
    records = verification.CASES[name]()
    assert records, f"{name} returned no records"
    failed = [r for r in records if not r["passed"]]
    assert not failed, "\n".join(
        f"{r['case']} {r['metric']}: {r['value']:.6g} vs {r['reference']:.6g} "
        f"(error {r['rel_error']:.2e} > {r['tolerance']:.1e})"
        for r in failed
    )
    for r in records:
        assert set(r) == {"case", "metric", "value", "reference", "rel_error", "tolerance",
                          "passed", "wall_time_s", "params"}


def test_sweep_writes_curves(tmp_path, monkeypatch):
    # a cheap sweep: fewer dt values and angles than the CLI's
    paths = verification.sweep(tmp_path)
    names = {p.name for p in paths}
    assert {"dem_dt_sweep.csv", "dem_dt_sweep.png", "chung_ooi_curves.png"} <= names
    rows = (tmp_path / "dem_dt_sweep.csv").read_text().strip().splitlines()[1:]
    errors = [float(r.split(",")[1]) for r in rows]
    # finer steps are more accurate: the error falls with steps per contact
    assert errors[-1] < errors[0]


def test_momentum_case_has_collisions():
    rec = verification.momentum_conservation(n_steps=20_000)[0]
    # the conservation claim is only meaningful if particles collided and lost energy
    assert rec["params"]["dissipated_J"] > 0
