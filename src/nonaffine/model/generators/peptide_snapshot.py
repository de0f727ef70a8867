"""The state of the peptide lattice at one time, and its persistence (``.npz``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from .peptide_lattice import MIN_SIZE
from .peptide_mapping import lattice_contacts


@dataclass(frozen=True, eq=False)
class LatticeSnapshot:
    """State of the peptide lattice at one time.

    Parameters
    ----------
    orient_yx : (L, L) int8
        ``-1`` for an empty site, else the orientation (hydrogen-bond direction) 0, 1, 2 of the
        peptide on site ``(ix, iy)`` (row ``iy``, column ``ix``).
    mcs : int
        Time in Monte Carlo steps (one MCS = one attempted move per peptide).
    xi, psi_h : float
        Anisotropy ``psi / psi_h`` and hydrophobic bond strength (kT).
    coverage : float
        Requested coverage (the realised one is :attr:`n_peptides` / L^2).
    seed : int
        Seed of the run.
    n_hbond, n_hydrophobic : int
        Numbers of hydrogen-bond and hydrophobic pairs, tracked incrementally by the run.
    n_accepted : int
        Accepted moves since the start of the run.
    """

    orient_yx: np.ndarray
    mcs: int
    xi: float
    psi_h: float
    coverage: float
    seed: int
    n_hbond: int
    n_hydrophobic: int
    n_accepted: int = 0

    def __post_init__(self):
        o = np.array(self.orient_yx, dtype=np.int8, copy=True)
        if o.ndim != 2 or o.shape[0] != o.shape[1] or o.shape[0] < MIN_SIZE:
            raise InputError(f"orientation array must be L x L with L >= {MIN_SIZE}, got {o.shape}")
        if o.min() < -1 or o.max() > 2:
            raise InputError("orientation array entries must be -1 (empty), 0, 1 or 2")
        o.setflags(write=False)
        object.__setattr__(self, "orient_yx", o)
        for name in ("mcs", "seed", "n_hbond", "n_hydrophobic", "n_accepted"):
            object.__setattr__(self, name, int(getattr(self, name)))
        for name in ("xi", "psi_h", "coverage"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def size(self) -> int:
        return self.orient_yx.shape[0]

    @property
    def psi(self) -> float:
        return self.xi * self.psi_h

    @property
    def occupied_yx(self) -> np.ndarray:
        return self.orient_yx >= 0

    @property
    def n_peptides(self) -> int:
        return int(np.count_nonzero(self.orient_yx >= 0))

    @property
    def energy(self) -> float:
        """Energy (kT) from the incrementally tracked contact numbers."""
        return -self.psi * self.n_hbond - self.psi_h * self.n_hydrophobic

    def recount(self) -> tuple[int, int]:
        """``(n_hbond, n_hydrophobic)`` recomputed from the orientations."""
        _, _, _, hb = lattice_contacts(self.orient_yx)
        return int(hb.sum()), int((~hb).sum())

    def recomputed_energy(self) -> float:
        n_hb, n_hp = self.recount()
        return -self.psi * n_hb - self.psi_h * n_hp

    # -- persistence ------------------------------------------------------------------------
    def to_npz(self, path) -> None:
        from ...util.atomic import atomic_path

        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, orient_yx=self.orient_yx, **{k: np.asarray(getattr(self, k)) for k in _SCALARS})

    @classmethod
    def from_npz(cls, path) -> LatticeSnapshot:
        from ...errors import DataFileError

        try:
            with open(path, "rb") as fh, np.load(fh) as z:  # our handle: numpy leaks its own on a bad zip
                kw = {k: z[k][()] for k in ("orient_yx", *_SCALARS)}
        except (OSError, KeyError, ValueError) as exc:
            raise DataFileError(path, None, f"not a peptide lattice snapshot ({exc})") from None
        return cls(**kw)


_SCALARS = ("mcs", "xi", "psi_h", "coverage", "seed", "n_hbond", "n_hydrophobic", "n_accepted")
