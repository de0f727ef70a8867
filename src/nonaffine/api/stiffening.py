"""Numbers read off a strain sweep (docs/prestrain.md, "Scenes and ensembles"): the local
stiffening exponent d ln K / d ln gamma and the critical strain at its maximum."""

from __future__ import annotations


def stiffening_slope(strain, modulus):
    """d ln K / d ln gamma of a sweep.

    Parameters
    ----------
    strain, modulus : sequence of float
        gamma and K(gamma) of the states, in increasing strain (a sweep's ``strain`` and
        ``differential_modulus`` columns).

    Returns
    -------
    (ndarray, ndarray)
        The strains with gamma > 0 and finite K > 0, and numpy's second-order ``gradient`` of
        ln K against ln gamma there (empty when fewer than three such states).
    """
    from ..observables.stiffening import log_slope

    return log_slope(strain, modulus)


def critical_strain(strain, modulus) -> float:
    """gamma_c: the strain of the largest d ln K / d ln gamma (:func:`stiffening_slope`).

    Parameters
    ----------
    strain, modulus : sequence of float
        gamma and K(gamma) of the states, in increasing strain.

    Returns
    -------
    float
        gamma_c, the inflection of K(gamma) on log axes; NaN when the maximum is at the first or
        last positive state (not bracketed) or there are fewer than three of them.
    """
    from ..observables.stiffening import critical_strain as _critical_strain

    return _critical_strain(strain, modulus)


__all__ = ["critical_strain", "stiffening_slope"]
