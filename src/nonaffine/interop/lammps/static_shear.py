"""The static shear modulus from LAMMPS itself (``inputs/static_shear.lmp``), against G(0).

LAMMPS shears the triclinic periodic box (``change_box all xy final xy0 +- g L_y remap``),
minimises to a force norm of 1e-15 and reports pxy; the modulus is the central difference
G = -(pxy(+g) - pxy(-g)) / (2 g). The package's G(0) (:func:`nonaffine.physics.bulk.static_modulus`,
the relaxed-energy route) is computed independently from the analytic Hessian, so agreement
(1e-5 relative or better on disordered networks well above the rigidity threshold) checks Xi,
G_A, the Lees-Edwards images and the pseudo-inverse together. A network is passed as a data file
(read fully periodic) or as a :class:`~nonaffine.model.network.Network`, written to a temporary
triclinic data file.
"""

from __future__ import annotations

import re
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from ...errors import LammpsError
from ...model.network import Network
from .deck import run_deck
from .paths import deck_path

DEFAULT_STRAIN = 1e-5
DEFAULT_FTOL = 1e-15
_LINE = re.compile(r"nonaffine: strain (\S+) pxy (\S+) energy (\S+) fnorm (\S+)")


@dataclass(frozen=True)
class StaticShearResult:
    """LAMMPS's modulus and ours for one network.

    Attributes
    ----------
    G_lammps : float        -(pxy(+g) - pxy(-g)) / (2 g) from the deck (modulus units)
    G_static : float        G(0) by the relaxed-energy route (nonaffine.physics.bulk.static_modulus)
    G_static_error : float  our estimated absolute error of G_static
    G_A : float             the Born term (affine modulus with prestress)
    strain : float          g
    pxy_w : tuple           pxy at strains 0, +g, -g
    fnorm_w : tuple         LAMMPS's final force norms at 0, +g, -g
    seconds : float         LAMMPS wall time
    """

    G_lammps: float
    G_static: float
    G_static_error: float
    G_A: float
    strain: float
    pxy_w: tuple
    fnorm_w: tuple
    seconds: float

    @property
    def relative_difference(self) -> float:
        return abs(self.G_lammps - self.G_static) / abs(self.G_static)

    def summary(self) -> str:
        return (
            f"G(0) nonaffine {self.G_static:.12g} (error <= {self.G_static_error:.1e}), "
            f"LAMMPS box shear {self.G_lammps:.12g} (strain +-{self.strain:g}), relative "
            f"difference {self.relative_difference:.2e}; G_A {self.G_A:.12g}"
        )


def run_static_shear(
    data,
    *,
    strain: float = DEFAULT_STRAIN,
    ftol: float = DEFAULT_FTOL,
    dimension: int = 2,
    nprocs: int = 1,
    timeout: float | None = None,
):
    """Run ``inputs/static_shear.lmp`` on the data file ``data``.

    Returns (G_lammps, pxy at 0, +g, -g, fnorm at 0, +g, -g, seconds). Raises LammpsError when
    the deck does not print its three states.
    """
    if not (strain > 0):
        raise LammpsError(f"the strain must be positive, got {strain}")
    res = run_deck(
        deck_path("static_shear.lmp"),
        {"data": Path(data), "strain": repr(float(strain)), "ftol": repr(float(ftol)), "dim": str(int(dimension))},
        nprocs=nprocs,
        timeout=timeout,
    )
    pxy, fnorm = {}, {}
    for line in res.printed():
        m = _LINE.match(line)
        if m:
            key = m.group(1)[0] if m.group(1)[0] in "+-" else "0"
            pxy[key] = float(m.group(2))
            fnorm[key] = float(m.group(4))
    if set(pxy) != {"0", "+", "-"}:
        raise LammpsError("static_shear.lmp did not print the stress at strains 0, +g and -g")
    G = -(pxy["+"] - pxy["-"]) / (2.0 * strain)
    return G, (pxy["0"], pxy["+"], pxy["-"]), (fnorm["0"], fnorm["+"], fnorm["-"]), res.seconds


def static_shear(
    source,
    *,
    strain: float = DEFAULT_STRAIN,
    ftol: float = DEFAULT_FTOL,
    bending_scale: float = 1.0,
    nprocs: int = 1,
    timeout: float | None = None,
) -> StaticShearResult:
    """LAMMPS's static modulus of a fully periodic network beside G(0) of the bulk protocol.

    ``source``: a data file (read with ``periodic=True``; it must carry an ``xy xz yz`` line)
    or a fully periodic :class:`Network`. ``bending_scale`` (Network only: it is applied by
    writing scaled bending constants) multiplies every bending constant in both computations.
    """
    from ...physics.bulk import check_periodic, static_modulus
    from ..io.lammps_data import read_lammps_data, write_lammps_data

    with tempfile.TemporaryDirectory(prefix="nonaffine-shear-") as tmp:
        if isinstance(source, Network):
            net = source if bending_scale == 1.0 else replace(source, c_t=source.c_t * bending_scale)
            check_periodic(net)
            path = Path(tmp) / "net.data"
            write_lammps_data(net, path)
        else:
            if bending_scale != 1.0:
                raise LammpsError("bending_scale applies to a Network, not to a data file")
            path = Path(source)
            net = read_lammps_data(path, periodic=True)
        G, pxy, fnorm, seconds = run_static_shear(
            path, strain=strain, ftol=ftol, dimension=net.dimension, nprocs=nprocs, timeout=timeout
        )
    st = static_modulus(net)
    return StaticShearResult(
        G_lammps=G,
        G_static=st.G_static,
        G_static_error=st.error_abs,
        G_A=st.G_A,
        strain=strain,
        pxy_w=pxy,
        fnorm_w=fnorm,
        seconds=seconds,
    )
