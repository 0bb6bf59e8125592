"""The verification suite: every case passes against theory, records are well formed.

Each case states its theory and tolerance in its docstring (fem/verification.py);
here they are run at their default sizes and their records asserted.
"""

import csv
import json
import math

import numpy as np
import pytest

from fem import verification

KEYS = {"case", "metric", "value", "reference", "rel_error", "tolerance", "passed",
        "wall_time_s", "params"}


def check_records(records, case):
    assert records, case
    for r in records:
        assert set(r) == KEYS
        assert r["case"] == case
        assert r["passed"] == (r["rel_error"] <= r["tolerance"])
        assert math.isfinite(r["value"]) and r["wall_time_s"] >= 0.0
        json.dumps(r)  # the CLI prints them as JSON
    failed = [(r["metric"], r["value"], r["rel_error"]) for r in records if not r["passed"]]
    assert not failed, failed


FAST = ["patch_test", "traction_patch_test", "consistent_nodal_forces", "cantilever",
        "locking", "thin_plate", "bar_mode", "newmark_energy", "central_stability"]


@pytest.mark.verification
@pytest.mark.parametrize("case", FAST)
def test_case_passes(case):
    check_records(verification.CASES[case](), case)


@pytest.mark.verification
def test_convergence_orders():
    records = verification.convergence()
    check_records(records, "convergence")
    orders = {r["metric"].split(":")[0]: r["value"] for r in records}
    assert orders["tri P1"] == pytest.approx(2.0, abs=0.14)
    assert orders["tri P2"] == pytest.approx(3.0, abs=0.21)
    assert orders["tet P1"] == pytest.approx(2.0, abs=0.14)
    assert orders["tet P2"] == pytest.approx(3.0, abs=0.21)


def test_cases_registry_matches_cli_contract():
    assert set(FAST) | {"convergence"} == set(verification.CASES)
    import inspect

    for fn in verification.CASES.values():
        for p in inspect.signature(fn).parameters.values():
            assert p.default is not inspect.Parameter.empty


@pytest.mark.verification
def test_patch_test_is_sensitive_to_a_wrong_stiffness(monkeypatch):
    """The patch test must fail if the element is wrong: scale one element's stiffness."""
    from fem import ElasticBody

    real_init = ElasticBody.__init__

    def broken_init(self, *args, **kwargs):
        real_init(self, *args, **kwargs)
        k = self.stiffness.tolil()
        k[0, 0] *= 1.01  # one corrupted entry breaks the constant-strain solution
        self.stiffness = k.tocsr()

    monkeypatch.setattr(ElasticBody, "__init__", broken_init)
    records = verification.patch_test()
    assert not all(r["passed"] for r in records)


def test_locking_record_fails_when_p1_does_not_lock(monkeypatch):
    monkeypatch.setattr(verification, "cantilever_deflection", lambda *a, **k: (0.99, 0.0, 1))
    records = verification.locking()
    p1 = [r for r in records if "P1" in r["metric"]]
    assert p1 and not any(r["passed"] for r in p1)


def test_sweep_writes_csv_and_png(tmp_path):
    paths = verification.sweep(tmp_path, divisions_2d=(4, 8), divisions_3d=(2, 3))
    assert [p.name for p in paths] == ["fem_convergence.csv", "fem_convergence.png"]
    with open(paths[0], encoding="ascii") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 8
    assert {"element", "order", "h_m", "n_dofs", "l2_rel_error", "wall_time_s"} <= set(rows[0])
    for element in ("tri", "tet"):
        for order in ("1", "2"):
            errs = [float(r["l2_rel_error"]) for r in rows
                    if r["element"] == element and r["order"] == order]
            assert errs[1] < errs[0]
    assert paths[1].stat().st_size > 1000
    assert np.all([float(r["wall_time_s"]) > 0 for r in rows])


def test_cli_verify_fem_json(capsys):
    from coupling.cli import main

    assert main(["verify", "fem", "--case", "traction_patch_test", "--json"]) == 0
    records = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert len(records) == 6 and all(r["passed"] for r in records)
    assert set(records[0]) == KEYS
