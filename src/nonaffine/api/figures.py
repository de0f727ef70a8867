"""Figure helpers (``na.figures``) of the ensemble plots, for workflows that draw their own.

Thin wrappers of :mod:`nonaffine.outputs.figures` (matplotlib is imported only when drawing).
"""

from __future__ import annotations


def time_label(mcs) -> str:
    """The label of a peptide gel's age.

    Parameters
    ----------
    mcs : int
        Age in Monte Carlo steps.

    Returns
    -------
    str
        ``$t = 4^{k}$ MCS`` (matplotlib mathtext) for a power of 4, else ``t = {mcs} MCS``.
    """
    from ..outputs.figures import time_label as _time_label

    return _time_label(mcs)


def band(
    ax, x, curves: dict, name: str, color, *, log: bool = True, label=None, fmt: str = "o-", fill: bool = True, **kw
):
    """Draw the median over members and the shaded 16-84 % band of one ensemble curve.

    Parameters
    ----------
    ax : matplotlib Axes
    x : (n,) float
        The abscissa.
    curves : dict
        A group's curves (:func:`nonaffine.api.analysis.group_curves`): ``{name}_members``
        (members x n), else ``{name}_mean`` and ``{name}_std``.
    name : str
        The curve, e.g. ``"G_storage_over_G_aff"``.
    color : matplotlib colour
    log : bool
        The band of a log axis (multiplicative spread of mean and std where members are missing).
    label, fmt, fill, **kw
        The line's label, format and keywords; ``fill=False``: no shaded band.

    Returns
    -------
    None
        Draws on ``ax``; where fewer members than the group's count have a value, that count is
        written next to the point.
    """
    from ..outputs.figures import band as _band

    return _band(ax, x, curves, name, color, log=log, label=label, fmt=fmt, fill=fill, **kw)


__all__ = ["band", "time_label"]
