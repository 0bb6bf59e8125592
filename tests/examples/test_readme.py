"""The README's Python example runs and does what it says."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"


def test_readme_dem_example(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "README has no python example"
    scope: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), scope)
    solver = scope["solver"]
    d = solver.diagnostics()
    weight = solver.particles.masses.sum() * 9.81
    # the settled bed rests on the floor
    assert -d["wall0_force_z"] == pytest.approx(weight, rel=0.01)
    assert "floor carries" in capsys.readouterr().out


def test_readme_fem_and_fluid_examples(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) >= 3
    fem_scope: dict = {}
    exec(compile(blocks[1], "README.md", "exec"), fem_scope)
    # Timoshenko tip deflection of the cantilever within 3%
    tip = fem_scope["u"][fem_scope["tip"], 2].mean()
    assert tip == pytest.approx(-2.02e-4, rel=0.03)
    fluid_scope: dict = {}
    exec(compile(blocks[2], "README.md", "exec"), fluid_scope)
    u, exact = fluid_scope["u"], fluid_scope["exact"]
    assert abs(u - exact).max() / exact.max() < 1e-9
