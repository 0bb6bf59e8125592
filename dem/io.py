"""Input and output: LAMMPS data and dump files in, ParaView-readable particles out."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import DemInputError


@dataclass
class LammpsData:
    """Content of a LAMMPS ``atom_style sphere`` data file (ids sorted ascending).

    ids, types : (n,) int64; diameters, densities : (n,) float64; positions,
    velocities, angular_velocities : (n, 3) float64; images : (n, 3) int64;
    box_lo, box_hi : (3,) float64. Units are those of the file.
    """

    ids: np.ndarray
    types: np.ndarray
    diameters: np.ndarray
    densities: np.ndarray
    positions: np.ndarray
    images: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray


def _section(lines: list[str], name: str, n: int, n_cols: int) -> np.ndarray | None:
    for k, line in enumerate(lines):
        if line.split("#")[0].strip() == name:
            rows = []
            q = k + 1
            while len(rows) < n and q < len(lines):
                s = lines[q].split("#")[0].split()
                q += 1
                if s and s[0][0].isalpha():
                    break  # the next section starts
                if s:
                    rows.append(s[:n_cols])
            if len(rows) < n:
                raise DemInputError(f"section {name} has {len(rows)} rows; header says {n}")
            widths = {len(r) for r in rows}
            if len(widths) != 1:
                raise DemInputError(
                    f"section {name} has rows of {sorted(widths)} columns; expected one width"
                )
            try:
                return np.array(rows, dtype=np.float64)
            except ValueError as exc:
                raise DemInputError(f"section {name} has a non-numeric entry: {exc}") from exc
    return None


def read_lammps_data(path) -> LammpsData:
    """Read a LAMMPS data file written for ``atom_style sphere``.

    ``Atoms`` lines are ``id type diameter density x y z [ix iy iz]``;
    ``Velocities`` lines ``id vx vy vz wx wy wz``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    LammpsData
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"LAMMPS data file {str(path)!r} does not exist")
    lines = path.read_text().splitlines()
    n = None
    lo = np.zeros(3)
    hi = np.zeros(3)
    for line in lines[1:60]:
        s = line.split("#")[0].split()
        if len(s) == 2 and s[1] == "atoms":
            n = int(s[0])
        for a, ax in enumerate("xyz"):
            if len(s) == 4 and s[2] == f"{ax}lo" and s[3] == f"{ax}hi":
                lo[a], hi[a] = float(s[0]), float(s[1])
    if n is None:
        raise DemInputError(f"{path.name}: no 'N atoms' line in the header")
    atoms = _section(lines, "Atoms", n, 10)
    if atoms is None:
        raise DemInputError(f"{path.name}: no Atoms section")
    if atoms.shape[1] < 7:
        raise DemInputError(f"{path.name}: Atoms lines need id type diameter density x y z")
    order = np.argsort(atoms[:, 0])
    atoms = atoms[order]
    images = atoms[:, 7:10].astype(np.int64) if atoms.shape[1] >= 10 else np.zeros((n, 3), int)
    vel = _section(lines, "Velocities", n, 7)
    if vel is None:
        vel = np.zeros((n, 7))
        vel[:, 0] = atoms[:, 0]
    vel = vel[np.argsort(vel[:, 0])]
    if not np.array_equal(vel[:, 0], atoms[:, 0]):
        raise DemInputError(f"{path.name}: Velocities ids do not match Atoms ids")
    return LammpsData(
        ids=atoms[:, 0].astype(np.int64), types=atoms[:, 1].astype(np.int64),
        diameters=atoms[:, 2].copy(), densities=atoms[:, 3].copy(),
        positions=atoms[:, 4:7].copy(), images=images,
        velocities=vel[:, 1:4].copy(), angular_velocities=vel[:, 4:7].copy(),
        box_lo=lo, box_hi=hi,
    )


def read_lammps_dump(path) -> list[dict[str, np.ndarray]]:
    """Read a text LAMMPS dump (``dump custom``): one dict of columns per frame.

    Each frame holds ``timestep`` (int) and one array per column named in the
    ``ITEM: ATOMS`` line, rows sorted by ``id`` when present.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"LAMMPS dump file {str(path)!r} does not exist")
    frames = []
    lines = path.read_text().splitlines()
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k + 1])
            n = int(lines[k + 3])
            head = lines[k + 8].split()[2:]
            data = np.array([lines[k + 9 + q].split() for q in range(n)], dtype=np.float64)
            frame = {"timestep": step}
            if "id" in head:
                data = data[np.argsort(data[:, head.index("id")])]
            for c, name in enumerate(head):
                frame[name] = data[:, c]
            frames.append(frame)
            k += 9 + n
        else:
            k += 1
    return frames


def write_particles(path: Path, solver) -> Path:
    """Write the particles of ``solver`` as a VTU point cloud (meshio).

    Point data: radius, velocity, angular_velocity, force, torque, id, fixed.
    Points are in the user's particle order.
    """
    import meshio

    view = solver.particles
    pts = view.positions
    n = pts.shape[0]
    mesh = meshio.Mesh(
        pts,
        [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
        point_data={
            "radius": view.radii,
            "velocity": view.velocities,
            "angular_velocity": view.angular_velocities,
            "force": view.forces,
            "torque": view.torques,
            "id": np.arange(n, dtype=np.int64),
            "fixed": view.fixed.astype(np.int8),
        },
    )
    path = Path(path)
    mesh.write(path)
    return path
