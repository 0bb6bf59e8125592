"""ParaView output of :class:`fluid.LBMSolver`: VTK XML ImageData (``.vti``) + ``.pvd`` series.

Why not meshio: meshio writes unstructured grids only, so a regular lattice
would be stored as explicit hexahedra (8 connectivity integers and 8 points per
cell, ~10x the bytes of the fields) and read back by ParaView as an
unstructured mesh (no image filters, slow slicing). VTK's ImageData format
describes the grid by origin, spacing and extent, and stores cell data only.
This writer is ~60 lines of standard-library code (XML + base64, the
``binary`` inline encoding with a UInt64 header), so it adds no dependency.

Format reference: "VTK File Formats", VTK User's Guide (Kitware), XML ImageData and
ParaView Data (``.pvd``) collection files.
"""

from __future__ import annotations

import base64
import re
import struct
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

_VTK_TYPES = {np.dtype(np.float64): "Float64", np.dtype(np.float32): "Float32",
              np.dtype(np.uint8): "UInt8", np.dtype(np.int32): "Int32",
              np.dtype(np.int64): "Int64"}


def _encode(a: np.ndarray) -> str:
    raw = np.ascontiguousarray(a).tobytes()
    return base64.b64encode(struct.pack("<Q", len(raw)) + raw).decode("ascii")


def write_vti(path: Path, shape: tuple[int, ...], spacing: float,
              cell_data: dict[str, np.ndarray], origin=(0.0, 0.0, 0.0)) -> Path:
    """Write cell data on a regular grid as a VTK ImageData file.

    Parameters
    ----------
    path : Path
        Output file (``.vti``).
    shape : tuple of 2 or 3 int
        Cells per axis; a 2D grid is written as one cell layer in z.
    spacing : float [m]
        Cell size.
    cell_data : dict name -> array of ``shape`` or ``(*shape, ncomp)``
        Fields indexed like the solver (``[i, j, k]``); written in VTK order (x fastest).
    origin : 3 floats [m]
        Position of the grid corner.
    """
    path = Path(path)
    shp = tuple(shape) + (1,) * (3 - len(shape))
    extent = " ".join(f"0 {n}" for n in shp)
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" '
        'header_type="UInt64">',
        f'  <ImageData WholeExtent="{extent}" Origin="{" ".join(repr(float(o)) for o in origin)}"'
        f' Spacing="{spacing!r} {spacing!r} {spacing!r}">',
        f'    <Piece Extent="{extent}">',
        "      <CellData>",
    ]
    for name, arr in cell_data.items():
        a = np.asarray(arr)
        if a.dtype == bool:
            a = a.astype(np.uint8)
        ncomp = 1 if a.ndim == len(shape) else a.shape[-1]
        a = a.reshape(shp + ((ncomp,) if ncomp > 1 else ()))
        # VTK order: x fastest -> transpose the spatial axes
        a = np.transpose(a, (2, 1, 0, 3) if ncomp > 1 else (2, 1, 0))
        vtype = _VTK_TYPES[a.dtype.newbyteorder("=")]
        lines.append(f'        <DataArray type="{vtype}" Name={quoteattr(name)} '
                     f'NumberOfComponents="{ncomp}" format="binary">')
        lines.append("          " + _encode(a.astype(a.dtype.newbyteorder("<"))))
        lines.append("        </DataArray>")
    lines += ["      </CellData>", "    </Piece>", "  </ImageData>", "</VTKFile>", ""]
    path.write_text("\n".join(lines), encoding="ascii")
    return path


def write_pvd(path: Path, entries: list[tuple[float, Path]]) -> Path:
    """Write a ParaView collection ``path`` listing ``(time [s], file)`` pairs."""
    path = Path(path)
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="1.0" byte_order="LittleEndian">',
             "  <Collection>"]
    for t, f in entries:
        rel = Path(f).name if Path(f).parent == path.parent else str(f)
        lines.append(f'    <DataSet timestep="{float(t)!r}" part="0" file={quoteattr(rel)}/>')
    lines += ["  </Collection>", "</VTKFile>", ""]
    path.write_text("\n".join(lines), encoding="ascii")
    return path


def read_pvd(path: Path) -> list[tuple[float, str]]:
    """Entries ``(time, file)`` of a collection written by :func:`write_pvd`."""
    text = Path(path).read_text(encoding="ascii")
    return [(float(t), f) for t, f in
            re.findall(r'timestep="([^"]+)" part="0" file="([^"]+)"', text)]


def read_vti(path: Path) -> dict[str, np.ndarray]:
    """Read back the cell arrays of a file written by :func:`write_vti` (VTK order, flat)."""
    text = Path(path).read_text(encoding="ascii")
    out = {}
    pat = (r'<DataArray type="(\w+)" Name="([^"]+)" NumberOfComponents="(\d+)" '
           r'format="binary">\s*(\S+)\s*</DataArray>')
    types = {v: k for k, v in _VTK_TYPES.items()}
    for vtype, name, ncomp, data in re.findall(pat, text):
        raw = base64.b64decode(data)
        (n,) = struct.unpack("<Q", raw[:8])
        a = np.frombuffer(raw[8:8 + n], dtype=types[vtype].newbyteorder("<"))
        out[name] = a.reshape(-1, int(ncomp)) if int(ncomp) > 1 else a
    return out


def write_frame(solver, path_stem: Path, series: bool = False) -> list[Path]:
    """Write one frame of ``solver`` as ``<path_stem>.vti``; with ``series``, add it to a
    ``.pvd`` collection and return both paths.

    The series file is ``<path_stem without trailing digits>.pvd`` in the same folder
    (e.g. ``fluid_0003`` -> ``fluid.pvd``); it lists every frame this solver wrote
    there. Fields: density [kg/m^3], pressure [Pa], velocity [m/s] (3 components;
    0 in z for 2D), solid (0/1).
    """
    path_stem = Path(path_stem)
    path_stem.parent.mkdir(parents=True, exist_ok=True)
    vel = solver.velocity
    if solver.dim == 2:
        vel = np.concatenate([vel, np.zeros((*solver.shape, 1))], axis=-1)
    vti = write_vti(path_stem.parent / (path_stem.name + ".vti"), solver.shape, solver.units.dx,
                    {"density": solver.density, "pressure": solver.pressure, "velocity": vel,
                     "solid": solver.solid})
    if not series:
        return [vti]
    base = re.sub(r"[_\-.]*\d+$", "", path_stem.name) or path_stem.name
    pvd = path_stem.parent / f"{base}.pvd"
    series = getattr(solver, "_output_series", None)
    if series is None or series[0] != pvd:
        series = (pvd, [])
        solver._output_series = series
    entries = [(t, f) for t, f in series[1] if Path(f) != vti] + [(solver.time, vti)]
    series[1][:] = entries
    write_pvd(pvd, entries)
    return [vti, pvd]
