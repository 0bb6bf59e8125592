"""The fem package imports neither dem, fluid nor coupling (DESIGN.md rule 1)."""

import ast
from pathlib import Path

FORBIDDEN = {"dem", "fluid", "coupling"}


def test_fem_does_not_import_other_physics():
    root = Path(__file__).resolve().parents[2] / "fem"
    files = sorted(root.glob("*.py"))
    assert len(files) >= 8
    for path in files:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""] if node.level == 0 else []
            else:
                continue
            for name in names:
                assert name.split(".")[0] not in FORBIDDEN, f"{path.name} imports {name}"
