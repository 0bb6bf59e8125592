"""DESIGN rule 1: dem, fem and fluid never import each other nor coupling; rule 4: a DEM-only
script pays for nothing else."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("dem", "fem", "fluid")
FORBIDDEN = {"dem", "fem", "fluid", "coupling"}


def _imported_top_levels(path: Path, package: str) -> set[str]:
    """Top-level package names a module imports (relative imports resolve to its own)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            names.add(package if node.level else (node.module or "").split(".")[0])
    return names


def _modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def test_import_scanner_sees_every_kind_of_import(tmp_path):
    src = tmp_path / "m.py"
    src.write_text(textwrap.dedent("""
        import fem.mesh as m
        from . import sibling
        def late():
            from coupling import Simulation
    """))
    assert _imported_top_levels(src, "dem") == {"fem", "dem", "coupling"}


@pytest.mark.parametrize("package", PACKAGES)
def test_solver_packages_do_not_import_each_other_or_coupling(package):
    modules = _modules(package)
    assert modules, f"package {package} has no modules"
    offenders = {}
    for path in modules:
        bad = _imported_top_levels(path, package) & (FORBIDDEN - {package})
        if bad:
            offenders[str(path.relative_to(ROOT))] = sorted(bad)
    assert not offenders, f"DESIGN rule 1 broken: {offenders}"


def test_dem_only_script_imports_neither_scikit_fem_nor_fluid():
    script = textwrap.dedent("""
        import sys
        import numpy as np
        import dem
        mat = dem.Material(2500.0, 1e7, 0.25, 0.5, 0.5)
        p = dem.Particles(np.array([[0.0, 0.0, 1.1e-3], [0.0, 0.0, 3.2e-3]]), 1e-3, mat)
        s = dem.DemSolver(p, dem.HertzMindlin(), walls=[dem.PlaneWall((0, 0, 0), (0, 0, 1), mat)],
                          gravity=(0, 0, -9.81))
        s.advance(s.stable_dt(), 20)
        assert s.step_count == 20
        loaded = sorted(m for m in sys.modules
                        if m.split(".")[0] in ("skfem", "fluid", "fem", "coupling"))
        print("LOADED", loaded)
    """)
    run = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "LOADED []" in run.stdout, run.stdout
