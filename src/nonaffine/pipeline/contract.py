"""The error-estimate contract of :func:`nonaffine.pipeline.analysis.analyse`, checked once,
after the solve.

A result whose achieved error estimate is above the requested rtol is refused
(:class:`~nonaffine.errors.AccuracyError`, a SolverError: exit status 2 and one line at the
command line) unless the caller opts in with ``accept_inaccurate=True`` (CLI
``--accept-inaccurate``, scene ``[solver] accept_inaccurate = true``); then the result is kept,
marked (``info.extra["accept_inaccurate"]``: the CSV header and results.h5 say so) and one
warning says by how much it misses.

The number checked is the one every output reports: for the boundary drive the route's
``info.error_estimate`` (the largest relative error of G' and of G'', each against itself, over
the frequencies); for the affine-solvent protocol ``max(error_w)``, its errors of G' and G''
relative to |G*| (docs/bulk.md). The solvers' own "above the requested rtol" warnings are
replaced by this check; every other warning of the solve (a flowing network, ...) is passed on
when the result is kept and folded into the refusal's line when it is not.
"""

from __future__ import annotations

import contextlib
import re
import warnings
from dataclasses import replace

import numpy as np

from ..errors import AccuracyError
from ..observables.results import BulkSpectra

#: the solvers' warnings that this check replaces
ABOVE_RTOL = re.compile(r"(achieved error estimate|estimated error) \S+ is above (the requested )?rtol")
FLOWS = "the network flows"


def achieved(spectra) -> float:
    """The contract's number of ``spectra`` (module docstring); NaN counts as above any rtol."""
    if isinstance(spectra, BulkSpectra):
        return float(np.max(spectra.error_w))
    return float(spectra.info.error_estimate)


@contextlib.contextmanager
def watching():
    """Collect the warnings of a solve (to be settled by :func:`settle`)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield caught


def settle(spectra, rtol: float, accept_inaccurate: bool, caught):
    """``spectra`` kept (marked when above rtol and accepted), or AccuracyError; the solve's other
    warnings passed on (all of them when there are no spectra)."""
    others = [w for w in caught if spectra is None or not ABOVE_RTOL.search(str(w.message))]
    if spectra is None:
        _pass_on(others)
        return None
    est = achieved(spectra)
    above = not est <= rtol
    if above and not accept_inaccurate:
        flows = next((str(w.message) for w in others if FLOWS in str(w.message)), None)
        why = f"; {flows}" if flows else ""
        raise AccuracyError(
            f"the {spectra.info.solver} route's achieved error estimate {est:.1e} is above the requested "
            f"rtol {rtol:g}{why}: raise rtol, or keep the result, marked, with "
            "--accept-inaccurate ([solver] accept_inaccurate = true; Python: accept_inaccurate=True)",
            estimate=est,
            rtol=rtol,
            route=spectra.info.solver,
        )
    _pass_on(others)
    if not above:
        return spectra
    warnings.warn(
        f"accept_inaccurate: the {spectra.info.solver} route's achieved error estimate {est:.1e} is above "
        f"the requested rtol {rtol:g}; the result is kept and marked so",
        RuntimeWarning,
        stacklevel=3,
    )
    info = replace(spectra.info, extra={**spectra.info.extra, "accept_inaccurate": True})
    return replace(spectra, info=info)


def _pass_on(caught) -> None:
    for w in caught:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def accepted(spectra) -> bool:
    """True when ``spectra`` is above its rtol and was kept on request."""
    return bool(spectra.info.extra.get("accept_inaccurate", False))
