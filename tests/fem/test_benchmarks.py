"""Benchmark records: keys with units, and the step costs no re-assembly."""

from fem import benchmarks


def test_hex_plate_small_has_unit_keys_and_cheap_steps():
    (case,) = benchmarks.hex_plate(threads=1, divisions=(6, 6, 2), n_steps=3)
    assert case["name"] == "hex_plate" and case["threads"] == 1
    assert case["n_dofs"] == 7 * 7 * 3 * 3
    for key in ("assembly_s", "dofs_per_s", "factorisation_s", "newmark_step_s",
                "central_step_s", "stable_dt_estimate_s", "peak_memory_mib"):
        assert case[key] > 0.0, key
    # a step is a back-solve / mat-vec, far cheaper than assembling K and M again
    assert case["newmark_step_s"] < case["assembly_s"]
    assert case["central_step_s"] < 0.2 * case["assembly_s"]
    assert set(benchmarks.CASES) == {"hex_plate"}
