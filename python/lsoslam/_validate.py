"""Input checks shared by the public classes.

Every public entry point converts its arrays here, so a wrong shape, dtype or a non-finite
value is a ``ValueError`` that names the argument and what was expected, raised before any
state changes. Integer and float32 arrays are accepted and converted to float64; booleans,
complex numbers, strings and objects are rejected.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np

_REAL_KINDS = "fiu"


def _shape_text(shape: Sequence[int | None]) -> str:
    names = iter("NMKLT")
    parts = [str(d) if d is not None else next(names, "n") for d in shape]
    return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"


def as_array(value: object, name: str, shape: Sequence[int | None], *, finite: bool = True) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of ``shape`` (``None``: any length)."""
    expected = _shape_text(shape)
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a real numeric array of shape {expected}; {exc}") from None
    if arr.dtype.kind not in _REAL_KINDS:
        raise ValueError(f"{name}: expected a real numeric array of shape {expected}, got dtype {arr.dtype}")
    if arr.ndim != len(shape) or any(d is not None and d != s for d, s in zip(shape, arr.shape)):
        raise ValueError(f"{name}: expected shape {expected}, got {arr.shape}")
    # np.ascontiguousarray would turn a 0-d array into shape (1,); asarray keeps the shape.
    arr = np.asarray(arr, dtype=np.float64, order="C")
    if finite and arr.size and not np.isfinite(arr).all():
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"{name}: expected finite values, got {arr[bad]} at index {bad if len(bad) > 1 else bad[0]}")
    return arr


def as_int(value: object, name: str, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """An integer (Python or numpy, not bool) within bounds."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name}: expected an integer, got {value!r}")
    out = int(value)
    if minimum is not None and out < minimum:
        raise ValueError(f"{name}: expected an integer >= {minimum}, got {out}")
    if maximum is not None and out > maximum:
        raise ValueError(f"{name}: expected an integer <= {maximum}, got {out}")
    return out


def as_seed(value: object) -> int:
    """A seed: an integer in [0, 2**64)."""
    return as_int(value, "seed", minimum=0, maximum=2**64 - 1)


def as_float(value: object, name: str, *, low: float | None = None, high: float | None = None, low_open: bool = False) -> float:
    """A finite real number within bounds (``low_open``: strictly above ``low``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}: expected a real number, got {value!r}")
    out = float(value)
    if not np.isfinite(out):
        raise ValueError(f"{name}: expected a finite number, got {out}")
    if low is not None and (out <= low if low_open else out < low):
        raise ValueError(f"{name}: expected a number {'>' if low_open else '>='} {low}, got {out}")
    if high is not None and out > high:
        raise ValueError(f"{name}: expected a number <= {high}, got {out}")
    return out


def as_noise(value: object, name: str, *, positive: bool) -> np.ndarray:
    """Two standard deviations, each finite and >= 0 (> 0 when ``positive``)."""
    arr = as_array(value, name, (2,))
    if (arr <= 0).any() if positive else (arr < 0).any():
        bound = "> 0" if positive else ">= 0"
        raise ValueError(f"{name}: expected two standard deviations {bound}, got {arr.tolist()}")
    return arr


def as_choice(value: object, name: str, choices: Sequence[str]) -> str:
    """One of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def as_observations(value: object, name: str = "observations") -> np.ndarray:
    """A ``(K, 3)`` observation set ``[range, bearing, id]`` with integral ids >= 0."""
    arr = as_array(value, name, (None, 3))
    ids = arr[:, 2]
    if ((ids < 0) | (ids != np.floor(ids))).any():
        k = int(np.argmax((ids < 0) | (ids != np.floor(ids))))
        raise ValueError(f"{name}: row {k}: expected a landmark id that is an integer >= 0, got {ids[k]}")
    return arr


def constructor_keywords(cls: type) -> frozenset[str]:
    """Names a class's constructor takes by keyword, following ``**kwargs`` up the MRO (as
    FastSlam1 passes them to its base)."""
    import inspect

    out: set[str] = set()
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        params = inspect.signature(init).parameters.values()
        out |= {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name != "self"}
        if not any(p.kind is p.VAR_KEYWORD for p in params):
            break
    return frozenset(out)
