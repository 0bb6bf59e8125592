"""Collision operators (BGK, TRT) with Guo forcing, and the generator of the fused kernels.

The fused stream-collide kernels in :mod:`fluid._stream_collide` are generated
from the stencil data by :func:`generate_source` and committed, so that
``cache=True`` works (Numba cannot cache functions created with ``exec``).
Regenerate with ``python -m fluid.collision``; a test checks the committed
file matches.

Equations (lattice units, ``c_s^2 = 1/3``):

- Equilibrium (Krueger et al. 2017, eq. 3.54):
  ``f_i^eq = w_i rho (1 + 3 c_i.u + 9/2 (c_i.u)^2 - 3/2 u.u)``.
- TRT (Ginzburg, Adv. Water Resour. 28 (2005) 1171, eqs. 3-4): with
  ``f_i^+- = (f_i +- f_ibar)/2`` and the same split of ``f^eq`` and of the source,
  ``f_i* = f_i - w+ (f_i^+ - f_i^eq+) - w- (f_i^- - f_i^eq-)``
  ``+ (1 - w+/2) S_i^+ + (1 - w-/2) S_i^-``,
  ``w+- = 1/tau+-``, magic parameter ``Lambda = (tau+ - 1/2)(tau- - 1/2)``.
  BGK is ``tau- = tau+``.
- Guo forcing (Guo, Zheng & Shi, PRE 65 (2002) 046308, eqs. 20 and 6):
  ``S_i = w_i [3 (c_i - u) + 9 (c_i.u) c_i] . F``, split into
  ``S_i^+ = w_i (9 (c_i.u)(c_i.F) - 3 u.F)`` and ``S_i^- = 3 w_i c_i.F``;
  velocity ``u = (sum_i f_i c_i + F/2) / rho`` (the half-force shift, eq. 19).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .errors import FluidInputError
from .stencils import D2Q9, D3Q19, D3Q27, Stencil
from .units import check_tau

#: default TRT magic parameter; puts a lattice-aligned bounce-back wall exactly halfway
#: (Ginzburg & Adler 1994; validation.md section 6.1)
MAGIC_DEFAULT = 3.0 / 16.0


@dataclass(frozen=True)
class BGKCollision:
    """Single-relaxation-time collision (Bhatnagar, Gross & Krook 1954; Qian et al. 1992).

    Parameters
    ----------
    tau : float [-]
        Relaxation time, > 0.5.
    """

    tau: float

    def omegas(self) -> tuple[float, float]:
        """Relaxation rates ``(omega+, omega-)``; equal for BGK."""
        check_tau(self.tau)
        return 1.0 / self.tau, 1.0 / self.tau

    @property
    def magic(self) -> float:
        """Equivalent ``Lambda = (tau - 1/2)^2``."""
        return (self.tau - 0.5) ** 2


@dataclass(frozen=True)
class TRTCollision:
    """Two-relaxation-time collision (Ginzburg 2005).

    Parameters
    ----------
    tau : float [-]
        Symmetric relaxation time ``tau+`` (sets the viscosity), > 0.5.
    magic : float [-]
        ``Lambda = (tau+ - 1/2)(tau- - 1/2)`` > 0; 3/16 makes the halfway bounce-back
        wall exact for Poiseuille flow.
    """

    tau: float
    magic: float = MAGIC_DEFAULT

    def omegas(self) -> tuple[float, float]:
        """Relaxation rates ``(1/tau+, 1/tau-)`` with ``tau- = 1/2 + Lambda/(tau+ - 1/2)``."""
        check_tau(self.tau)
        if not self.magic > 0.0:
            raise FluidInputError(
                f"magic={self.magic!r} must be > 0 (Lambda = (tau+ - 1/2)(tau- - 1/2)); "
                "use 3/16 (exact walls) or 1/4 (stability)")
        tau_minus = 0.5 + self.magic / (self.tau - 0.5)
        return 1.0 / self.tau, 1.0 / tau_minus


def make_collision(collision: str, tau: float, magic: float = MAGIC_DEFAULT):
    """Build ``BGKCollision`` or ``TRTCollision`` from a name (``"bgk"``, ``"trt"``)."""
    name = str(collision).lower()
    if name == "bgk":
        return BGKCollision(tau)
    if name == "trt":
        return TRTCollision(tau, magic)
    raise FluidInputError(f"collision={collision!r} is not known; choose 'bgk' or 'trt'")


# ------------------------------------------------------------------------------------
# kernel source generation
# ------------------------------------------------------------------------------------
_AXES = ("x", "y", "z")
_UVARS = ("ux", "uy", "uz")
_FVARS = ("Fx", "Fy", "Fz")


def _dot(c, names) -> str:
    terms = []
    for ci, n in zip(c, names, strict=False):
        if ci == 1:
            terms.append(f"+ {n}")
        elif ci == -1:
            terms.append(f"- {n}")
    s = " ".join(terms)
    return s[2:] if s.startswith("+ ") else "-" + s[2:]


def _cell_body(st: Stencil, minus: dict, plus: dict, indent: str, field: bool,
               store: bool) -> list[str]:
    d = st.d
    ax = _AXES[:d]
    here = ", ".join(ax)
    out = []
    for i, c in enumerate(st.c):
        idx = ", ".join(minus[a] if ci == 1 else plus[a] if ci == -1 else a
                        for a, ci in zip(ax, c, strict=True))
        out.append(f"f{i} = s{i}[{idx}]")
    out.append("rho = " + " + ".join(f"f{i}" for i in range(st.q)))
    for a in range(d):
        pos = [f"f{i}" for i in range(st.q) if st.c[i, a] == 1]
        neg = [f"f{i}" for i in range(st.q) if st.c[i, a] == -1]
        out.append(f"j{_AXES[a]} = ({' + '.join(pos)}) - ({' + '.join(neg)})")
    for a in range(d):
        if field:
            out.append(f"{_FVARS[a]} = g{_AXES[a]} + fscale * force[{here}, {a}]")
        else:
            out.append(f"{_FVARS[a]} = g{_AXES[a]}")
    out.append("inv_rho = 1.0 / rho")
    for a in range(d):
        out.append(f"{_UVARS[a]} = (j{_AXES[a]} + 0.5 * {_FVARS[a]}) * inv_rho")
    out.append("usq = " + " + ".join(f"{u} * {u}" for u in _UVARS[:d]))
    out.append("uF = " + " + ".join(f"{u} * {f}" for u, f in zip(_UVARS[:d], _FVARS[:d],
                                                                   strict=True)))
    if store:
        out.append(f"rho_out[{here}] = rho")
        for a in range(d):
            out.append(f"u{_AXES[a]}_out[{here}] = {_UVARS[a]}")
    out.append("base = 1.0 - 1.5 * usq")
    w0 = float(st.w[0])
    out.append(f"d0[{here}] = f0 - omega_p * (f0 - {w0!r} * rho * base) "
               f"- sfp * {w0!r} * 3.0 * uF")
    for k in range((st.q - 1) // 2):
        i, j = 2 * k + 1, 2 * k + 2
        c = st.c[i]
        wi = float(st.w[i])
        out.append(f"cu = {_dot(c, _UVARS)}")
        out.append(f"cF = {_dot(c, _FVARS)}")
        out.append(f"wr = {wi!r} * rho")
        out.append(f"dp = omega_p * (0.5 * (f{i} + f{j}) - wr * (base + 4.5 * cu * cu)) "
                   f"- sfp * {wi!r} * (9.0 * cu * cF - 3.0 * uF)")
        out.append(f"dm = omega_m * (0.5 * (f{i} - f{j}) - wr * 3.0 * cu) "
                   f"- sfm * {wi!r} * 3.0 * cF")
        out.append(f"d{i}[{here}] = f{i} - dp - dm")
        out.append(f"d{j}[{here}] = f{j} - dp + dm")
    return [indent + line for line in out]


def _variant_name(st: Stencil, field: bool, store: bool) -> str:
    return f"stream_collide_{st.name.lower()}{'_force' if field else ''}{'_store' if store else ''}"


def _kernel_source(st: Stencil, field: bool, store: bool) -> str:
    """One specialised kernel; branches on flags inside the cell loop stop vectorisation
    (measured: 32 -> 16 MLUPS for a ``store`` flag, -> 9 for a ``use_field`` flag)."""
    d, q = st.d, st.q
    ax = _AXES[:d]
    srcs = ", ".join(f"s{i}" for i in range(q))
    dsts = ", ".join(f"d{i}" for i in range(q))
    uouts = ", ".join(f"u{a}_out" for a in ax)
    gs = ", ".join(f"g{a}" for a in ax)
    inner = ax[-1]
    L = ["", "", "@numba.njit(**PARALLEL)"]
    L.append(f"def {_variant_name(st, field, store)}({srcs},")
    L.append(f"        {dsts},")
    L.append(f"        force, rho_out, {uouts}, omega_p, omega_m, {gs}, fscale):"
             "  # pragma: no cover")
    L.append(f'    """Fused pull-stream + TRT/BGK + Guo collision, {st.name}'
             f'{", per-cell force" if field else ""}{", storing rho and u" if store else ""}.')
    L.append("")
    L.append("    ``s*`` hold post-collision populations of the previous step, one array")
    L.append("    per direction (separate arguments so the compiler sees no aliasing);")
    L.append("    ``d*`` receive the new post-collision populations. Periodic wrap on")
    L.append("    every axis; walls act through ghost values written into ``s*`` by")
    L.append("    ``_kernels.apply_links`` beforehand. See :mod:`fluid.collision`.")
    L.append('    """')
    L.append(f"    {', '.join('n' + a for a in ax)} = s0.shape")
    L.append("    sfp = 1.0 - 0.5 * omega_p")
    L.append("    sfm = 1.0 - 0.5 * omega_m")
    L.append("    for x in numba.prange(nx):")
    L.append("        xm = x - 1 if x > 0 else nx - 1")
    L.append("        xp = x + 1 if x < nx - 1 else 0")
    ind = "        "
    for a in ax[1:-1]:
        L.append(f"{ind}for {a} in range(n{a}):")
        ind += "    "
        L.append(f"{ind}{a}m = {a} - 1 if {a} > 0 else n{a} - 1")
        L.append(f"{ind}{a}p = {a} + 1 if {a} < n{a} - 1 else 0")
    minus = {a: f"{a}m" for a in ax}
    plus = {a: f"{a}p" for a in ax}
    # interior of the innermost axis: no wrap, contiguous access
    L.append(f"{ind}for {inner} in range(1, n{inner} - 1):")
    mi = dict(minus)
    pl = dict(plus)
    mi[inner] = f"{inner} - 1"
    pl[inner] = f"{inner} + 1"
    L.extend(_cell_body(st, mi, pl, ind + "    ", field, store))
    # the two wrapped ends of the innermost axis
    L.append(f"{ind}for e in range(min(2, n{inner})):")
    L.append(f"{ind}    {inner} = 0 if e == 0 else n{inner} - 1")
    L.append(f"{ind}    {inner}m = {inner} - 1 if {inner} > 0 else n{inner} - 1")
    L.append(f"{ind}    {inner}p = {inner} + 1 if {inner} < n{inner} - 1 else 0")
    L.extend(_cell_body(st, minus, plus, ind + "    ", field, store))
    return "\n".join(L) + "\n"


def _driver_source(st: Stencil, field: bool) -> str:
    q = st.q
    ax = _AXES[: st.d]
    name = f"run_{st.name.lower()}{'_force' if field else ''}"
    uouts = ", ".join(f"u{a}_out" for a in ax)
    gs = ", ".join(f"g{a}" for a in ax)
    L = ["", "", "@numba.njit(**HOT)"]
    L.append(f"def {name}(fa, fb, n_steps, solid_cells, force, rho_out, {uouts}, omega_p,")
    L.append(f"        omega_m, {gs}, fscale, links, link_buf, cw):  # pragma: no cover")
    L.append(f'    """Take ``n_steps`` {st.name} steps'
             f'{" with a per-cell force" if field else ""}, alternating ``fa -> fb -> fa``.')
    L.append("")
    L.append("    ``fa`` (q, *shape) holds the current post-collision populations; after an")
    L.append("    odd number of steps the result is in ``fb``. Each step: boundary links")
    L.append("    (``_kernels.apply_links``), the fused kernel, then the solid cells are reset")
    L.append("    to rest (``_kernels.reset_solid``; the kernel has no branch for them, and")
    L.append("    their inputs are finite ghost or rest values). ``rho_out`` and ``u*_out``")
    L.append("    are written on the last step only (solid cells there: reset by the caller).")
    L.append('    """')
    L.append("    n_cells = fa[0].size")
    L.append(f"    fa2 = fa.reshape(({q}, n_cells))")
    L.append(f"    fb2 = fb.reshape(({q}, n_cells))")
    L.append("    for s in range(n_steps):")
    L.append("        store = s == n_steps - 1")
    for parity, (a, b) in enumerate((("fa", "fb"), ("fb", "fa"))):
        L.append(f"        {'if s % 2 == 0' if parity == 0 else 'else'}:")
        L.append(f"            apply_links({a}2, links, link_buf, cw[0], cw[1])")
        for st_flag in (False, True):
            L.append(f"            {'if store' if st_flag else 'if not store'}:")
            L.append(f"                {_variant_name(st, field, st_flag)}("
                     + ", ".join(f"{a}[{i}]" for i in range(q)) + ",")
            L.append("                    " + ", ".join(f"{b}[{i}]" for i in range(q)) + ",")
            L.append(f"                    force, rho_out, {uouts}, omega_p, omega_m, {gs},"
                     " fscale)")
        L.append(f"            reset_solid({b}2, solid_cells, cw[1])")
    return "\n".join(L) + "\n"


def generate_source() -> str:
    """Source text of :mod:`fluid._stream_collide` (D2Q9, D3Q19, D3Q27)."""
    head = [
        '"""Fused stream-collide kernels. GENERATED by ``python -m fluid.collision``; do not edit.',
        "",
        "Equations: see :mod:`fluid.collision`.",
        '"""',
        "",
        "# ruff: noqa: E501",
        "import numba",
        "",
        "from ._config import HOT, PARALLEL",
        "from ._kernels import apply_links, reset_solid",
        "",
    ]
    body = []
    for st in (D2Q9, D3Q19, D3Q27):
        for field in (False, True):
            for store in (False, True):
                body.append(_kernel_source(st, field, store))
            body.append(_driver_source(st, field))
    return "\n".join(head) + "".join(body)


GENERATED_PATH = Path(__file__).with_name("_stream_collide.py")

if __name__ == "__main__":
    GENERATED_PATH.write_text(generate_source(), encoding="ascii")
