import pytest

from fluid import benchmarks as B


def test_benchmark_record_and_bandwidth_ratio():
    """A tiny D2Q9 case gives a complete record whose fraction is MLUPS x bytes / bandwidth."""
    r = B.lbm_throughput((64, 64), "D2Q9", threads=1, n_steps=4, repeats=2, triad_n=2**20)
    for key in ("name", "threads", "mlups", "bytes_per_update", "bandwidth_gb_per_s",
                "bandwidth_fraction", "peak_memory_mib"):
        assert key in r
    assert r["bytes_per_update"] == 9 * 24 and r["mlups"] > 0
    assert r["bandwidth_fraction"] == pytest.approx(
        r["mlups"] * 1e6 * r["bytes_per_update"] / (r["bandwidth_gb_per_s"] * 1e9))
    # two population sets + rho + u + force: (2 q + 1 + 2 d) float64 per cell
    assert r["solver_memory_mib"] == pytest.approx(64 * 64 * (18 + 5) * 8 / 2**20)
    assert set(B.CASES) == {"d3q19_128", "d2q9_1024"}
