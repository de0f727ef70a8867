"""Numbers on the command line: one parsing style for every option.

Each function returns an argparse ``type``: it turns the option's text into a value or raises
``argparse.ArgumentTypeError``, which the parser turns into one line naming the option
(``nonaffine spectra: argument --drag: must be > 0, got -1``). NaN and infinities are refused
everywhere; integers have no float spelling ('1e3' and '2.5' are refused). The syntax is the one
of :mod:`nonaffine.util.strict_numbers` (ASCII digits only: no '1_0', no fullwidth digits).
"""

from __future__ import annotations

import argparse
import math

from ..api.tools import strict_float, strict_int


def real(low: float | None = None, high: float | None = None, *, low_open: bool = True, high_open: bool = True):
    """A finite float in the interval (low, high); ``low_open``/``high_open`` choose the ends."""
    lo_s = "" if low is None else ("(" if low_open else "[") + f"{low:g}"
    hi_s = "" if high is None else f"{high:g}" + (")" if high_open else "]")

    def parse(text: str) -> float:
        try:
            v = strict_float(text.strip(" \t"))
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        if low is not None and (v < low or (low_open and v == low)):
            raise argparse.ArgumentTypeError(f"must be {'>' if low_open else '>='} {low:g}, got {text}")
        if high is not None and (v > high or (high_open and v == high)):
            raise argparse.ArgumentTypeError(f"must be {'<' if high_open else '<='} {high:g}, got {text}")
        return v

    parse.__name__ = f"number in {lo_s or '(-inf'}, {hi_s or 'inf)'}"
    return parse


def integer(low: int | None = None, high: int | None = None):
    """An integer in ``low..high`` (either end may be None)."""

    def parse(text: str) -> int:
        try:
            v = strict_int(text.strip(" \t"))
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if low is not None and v < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {v}")
        if high is not None and v > high:
            raise argparse.ArgumentTypeError(f"must be at most {high}, got {v}")
        return v

    parse.__name__ = "integer"
    return parse


def real_list(low: float | None = None, *, low_open: bool = True, what: str = "numbers"):
    """A comma-separated, non-empty list of finite floats above ``low`` (order kept)."""
    one = real(low, low_open=low_open)

    def parse(text: str) -> list[float]:
        return _items(text, one, what)

    parse.__name__ = f"list of {what}"
    return parse


def integer_list(low: int | None = None, *, what: str = "integers"):
    """A comma-separated, non-empty list of integers >= ``low`` (order kept)."""
    one = integer(low)

    def parse(text: str) -> list[int]:
        return _items(text, one, what)

    parse.__name__ = f"list of {what}"
    return parse


def _items(text: str, one, what: str) -> list:
    words = [w.strip(" \t") for w in text.split(",")]
    if not any(words):
        raise argparse.ArgumentTypeError(f"empty list of {what}")
    if not all(words):  # '1,,2', '1,', ',2': a typo, not a list of two
        raise argparse.ArgumentTypeError(f"{what}: empty item in {text!r}")
    try:
        return [one(w) for w in words]
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"{what}: {exc} (in {text!r})") from None


finite = real()
positive = real(0.0)
non_negative = real(0.0, low_open=False)
rtol_type = real(0.0, 1.0)  # rtol in (0, 1)
floppy_tol_type = real(0.0, 1.0, low_open=False)  # floppy tolerance in [0, 1)
count = integer(1)
