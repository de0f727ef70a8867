"""The shear drive and its read-out (docs/conventions.md, "Drive, strain, stress").

- Force amplitude ``f_d``: +f0 x on each top node, -f0 x on each bottom node.
- Strain read-out ``r_d``: the complex strain is ``gamma* = r_d . U_d``, the mean over boundary
  nodes of U_ix / (y_i - Y_M), Y_M = (y_top + y_bot) / 2.
- Stress ``sigma = f0 n_top / L_x`` (force per unit length along x) in 2D,
  ``f0 n_top / (L_x L_z)`` (force per area) in 3D.
- Affine modulus ``G_aff = (1/V) sum_b k_b l_b^2 (n_bx n_by)^2``, V = L_x (y_top - y_bot) in 2D
  and L_x L_z (y_top - y_bot) in 3D.

Dimension is data: d = ``net.dimension``; node i's x displacement is ``U[d * i]``.

Read-out heights: y_i are the nodes' positions, unless ``net.meta[READOUT_KEY]`` maps the atom ID
of every boundary node to a height (a state of the strip under prestress carries its reference
state's heights so, :mod:`.prestress`; its data file keeps them): then y_i, y_top, y_bot and
the height are those.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, NetworkError
from ..model.network import Network

READOUT_KEY = "readout_heights"  # meta: {atom ID: the read-out height y} of the boundary nodes


@dataclass(frozen=True)
class Drive:
    """The shear drive of one network: force, strain read-out, stress and geometry.

    Attributes
    ----------
    f_d : (dN,) float       force amplitude
    r_d : (dN,) float       strain read-out, gamma* = r_d . U
    sigma : float           stress amplitude, force / length (2D), force / area (3D)
    f0 : float              force per boundary node
    y_mid : float           Y_M
    height : float          y_top - y_bot
    length_x : float        L_x
    length_z : float        L_z (3D); 1 in 2D
    dimension : int         d
    """

    f_d: np.ndarray
    r_d: np.ndarray
    sigma: float
    f0: float
    y_mid: float
    height: float
    length_x: float
    n_top: int
    n_bottom: int
    balanced: bool = False
    length_z: float = 1.0
    dimension: int = 2

    @property
    def net_force(self) -> float:
        return float(self.f_d[0 :: self.dimension].sum())


def shear_drive(net: Network, f0: float = 1.0, *, balance: bool = False) -> Drive:
    """Build the boundary shear drive of ``net``; raises NetworkError without a usable boundary.

    docs/conventions.md puts +f0 on every top node and -f0 on every bottom node. When the two counts
    differ the drive has a net force and the whole network drifts (a floppy translation is
    driven). ``balance=True`` instead gives each bottom node -f0 n_top / n_bottom, so that the
    forces on the two surfaces sum to the same stress, as the paper describes.
    """
    if not (np.isfinite(f0) and f0 > 0):
        raise InputError(f"force amplitude f0 must be positive, got {f0}")
    net.check_boundary()
    if net.box_x is None:
        raise NetworkError("the network has no periodic box length in x, needed for the stress")
    d = net.dimension
    length_z = net.length_z
    top, bot = net.top_n, net.bottom_n
    y_n = readout_heights(net)
    y_top, y_bot = float(y_n[top].mean()), float(y_n[bot].mean())
    y_mid = 0.5 * (y_top + y_bot)
    f_d = np.zeros(net.n_dof)
    f_d[d * top] += f0
    f_d[d * bot] -= f0 * (top.size / bot.size if balance else 1.0)
    boundary = np.concatenate([top, bot])
    dy = y_n[boundary] - y_mid
    r_d = np.zeros(net.n_dof)
    np.add.at(r_d, d * boundary, 1.0 / (dy * boundary.size))
    sigma = f0 * top.size / net.box_x if d == 2 else f0 * top.size / (net.box_x * length_z)
    return Drive(
        f_d=f_d,
        r_d=r_d,
        sigma=sigma,
        f0=f0,
        y_mid=y_mid,
        height=y_top - y_bot,
        length_x=net.box_x,
        n_top=top.size,
        n_bottom=bot.size,
        balanced=balance,
        length_z=length_z,
        dimension=d,
    )


def readout_heights(net: Network) -> np.ndarray:
    """(N,) the heights y_i of the strain read-out (module docstring): the positions' y, with
    the boundary nodes' carried heights where ``net.meta[READOUT_KEY]`` names every one of them."""
    y_n = np.array(net.r_nc[:, 1], dtype=float)
    carried = net.meta.get(READOUT_KEY)
    if carried:
        boundary = np.concatenate([net.top_n, net.bottom_n])
        ids = net.atom_id_n[boundary]
        if all(int(i) in carried for i in ids):
            y_n[boundary] = [float(carried[int(i)]) for i in ids]
    return y_n


def affine_modulus(net: Network, drive: Drive) -> float:
    """G_aff = (1/V) sum_b k_b l_b^2 (n_bx n_by)^2 at the network's own configuration.

    V = L_x (y_top - y_bot) in 2D, L_x L_z (y_top - y_bot) in 3D.
    """
    d_bc = net.bond_vectors()
    l2_b = np.einsum("bc,bc->b", d_bc, d_bc)
    n_bc = d_bc / np.sqrt(l2_b)[:, None]  # unit vectors first: l^4 would leave the doubles sooner
    nxny2_b = (n_bc[:, 0] * n_bc[:, 1]) ** 2
    volume = drive.length_x * drive.height
    if drive.dimension == 3:
        volume = volume * drive.length_z
    return float(np.sum(net.k_b * l2_b * nxny2_b) / volume)
