"""Numbers read off a strain sweep: the local stiffening exponent d ln K / d ln gamma and the
critical strain gamma_c at its maximum (docs/prestrain.md, "Ensembles and gamma_c").

The rule is that of Sharma et al., Nat. Phys. 12, 584 (2016) (arXiv:1506.07792) for networks
with bending, as this project states it: gamma_c is the strain where d ln K / d ln gamma is
largest (the inflection of K(gamma) on log axes). The derivative is numpy's second-order
``gradient`` of ln K against ln gamma over the states with gamma > 0 and K > 0, in their order;
a maximum at the first or last such state is not bracketed and gives NaN.
"""

from __future__ import annotations

import numpy as np


def log_slope(strain, modulus) -> tuple[np.ndarray, np.ndarray]:
    """(gamma, d ln K / d ln gamma) at the states with gamma > 0 and finite K > 0 (fewer than
    three such states: empty arrays)."""
    g = np.asarray(strain, float)
    k = np.asarray(modulus, float)
    keep = (g > 0) & np.isfinite(k) & (k > 0)
    g, k = g[keep], k[keep]
    if g.size < 3:
        return np.zeros(0), np.zeros(0)
    return g, np.gradient(np.log(k), np.log(g))


def critical_strain(strain, modulus) -> float:
    """gamma_c: the strain of the largest d ln K / d ln gamma (module docstring); NaN when the
    maximum is at an end of the sweep or there are fewer than three positive states."""
    g, s = log_slope(strain, modulus)
    if g.size == 0:
        return float("nan")
    i = int(np.argmax(s))
    return float(g[i]) if 0 < i < g.size - 1 else float("nan")


__all__ = ["critical_strain", "log_slope"]
