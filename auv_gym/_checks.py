"""Type checks and scalar rules shared by :mod:`auv_gym.config` and
:mod:`auv_gym.randomization` (a leaf module: it imports nothing of ``auv_gym``, so the two
can import it, and each other one way, without a cycle). The public names are re-exported by
:mod:`auv_gym.config`, where they have always been importable.

Scalars follow one rule everywhere (:func:`as_real`, :func:`as_int`, :func:`check_seed`): a real
number is any :class:`numbers.Real` (Python or NumPy scalars, ``np.float32`` included), an
integer any :class:`numbers.Integral` (``np.int64`` included); ``bool`` is neither.
"""

from __future__ import annotations

import decimal
import math
import numbers
import reprlib
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["MAX_DEPTH", "as_int", "as_real", "check_seed", "check_types", "fmt_num", "plain"]

#: How deep a configuration may nest (the schema itself is 4 levels deep).
MAX_DEPTH = 16


def fmt_num(x: Any) -> str:
    """A number as a message shows it: ``repr`` for a float (shortest round trip, in exponent
    form below 1e-4 and from 1e16 up), an int as is up to 16 digits, else 6 significant
    digits in exponent form (``10**400`` is ``1e+400``)."""
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        return repr(x)
    if isinstance(x, numbers.Integral):
        i = int(x)
        if abs(i) < 10**16:
            return str(i)
        mantissa, exp = f"{decimal.Decimal(i):.6e}".split("e")
        return f"{mantissa.rstrip('0').rstrip('.')}e{exp}"
    f = float(x)
    return repr(f)


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother = 3, 60, 60


def _brief(x: Any) -> str:
    """``repr(x)`` cut to a readable length (a 100k-deep dict or a huge string included)."""
    return _REPR.repr(x)


def _is_number(x: object) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool | np.bool_)


def as_real(value: Any, field: str) -> float:
    """``value`` as a finite float: any :class:`numbers.Real` but ``bool`` (Python and NumPy
    scalars alike).

    Raises:
        TypeError: not a real number (``bool`` included).
        ValueError: NaN, infinite, or too large for a float (``10**400``).
    """
    if not _is_number(value):
        raise TypeError(f"{field} must be a real number, got {type(value).__name__} {_brief(value)}")
    try:
        f = float(value)
    except OverflowError:
        raise ValueError(f"invalid {field} = {fmt_num(value)}: must be finite (it is too large for a float)") from None
    if not math.isfinite(f):
        raise ValueError(f"invalid {field} = {fmt_num(f)}: must be finite")
    return f


def as_int(value: Any, field: str, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int: any :class:`numbers.Integral` but ``bool`` (``np.int64``
    included), in ``[lo, hi]`` where given.

    Raises:
        TypeError: not an integer (``1.0`` and ``True`` included).
        ValueError: outside ``[lo, hi]``.
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{field} must be an int, got {type(value).__name__} {_brief(value)}")
    i = int(value)
    if lo is not None and i < lo:
        raise ValueError(f"invalid {field} = {fmt_num(i)}: must be an integer >= {lo}")
    if hi is not None and i > hi:
        raise ValueError(f"invalid {field} = {fmt_num(i)}: must be an integer <= {hi}")
    return i


def check_seed(seed: Any, field: str = "seed") -> int | None:
    """A reset seed: ``None`` or an integer >= 0 (:func:`as_int`), as the native vector envs
    read it. Gymnasium's ``seeding.np_random`` takes a Python int only (and so ``True``); here
    NumPy integers are accepted and ``bool`` is not, the same in every env.

    Raises:
        TypeError: not ``None`` or an integer.
        ValueError: a negative integer.
    """
    return None if seed is None else as_int(seed, field, 0)


#: Fields whose values are names (strings), and the allowed names where Python checks them.
_NAME_FIELDS: dict[str, tuple[str, ...] | None] = {
    "kind": None, "source": None, "heading": None, "observation": None,
    "context": ("off", "info", "observation"),
    "numerics": ("legacy", "portable"),
    "streams": ("per_env", "counter"),
    "normals": ("double", "single"),
}
#: Fields whose values are integers >= 0 (the rest are real numbers).
_INT_FIELDS = ("substeps", "delay_steps", "num_legs", "num_harmonics")
_U32_MAX = 2**32 - 1  # the kernel holds them as u32 (their own ranges are the kernel's)


def _short(path: str) -> str:
    return path if len(path) <= 200 else f"{path[:120]}...{path[-60:]}"


def plain(value: Any, path: str, depth: int = 0) -> Any:
    """A configuration (or any part of it) as plain JSON values, its types checked (ranges are
    the kernel's): names are strings (:data:`_NAME_FIELDS`), ``first_turn_left`` a bool,
    :data:`_INT_FIELDS` integers >= 0 (:func:`as_int`), every other leaf a finite real number
    (:func:`as_real`) or a list of them (lists, tuples and NumPy arrays). A fresh copy.

    Raises:
        TypeError: a value of the wrong type, naming its dotted path.
        ValueError: a non-finite number, a negative integer, an unknown context name, or
            nesting deeper than :data:`MAX_DEPTH`.
    """
    if depth > MAX_DEPTH:
        raise ValueError(f"invalid {_short(path)}: the configuration nests more than {MAX_DEPTH} levels deep")
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{_short(path)}: keys must be strings, got {_brief(k)}")
            sub = f"{path}.{k}" if path else k
            if k in _NAME_FIELDS:
                if not isinstance(v, str):
                    raise TypeError(f"{_short(sub)} must be a string, got {type(v).__name__} {_brief(v)}")
                allowed = _NAME_FIELDS[k]
                if allowed is not None and v not in allowed:
                    raise ValueError(f"invalid {_short(sub)} = {_brief(v)}: expected one of {list(allowed)}")
                out[k] = v
            elif k == "first_turn_left":
                if not isinstance(v, bool | np.bool_):
                    raise TypeError(f"{_short(sub)} must be a bool, got {type(v).__name__} {_brief(v)}")
                out[k] = bool(v)
            elif k in _INT_FIELDS:
                out[k] = as_int(v, _short(sub), 0, _U32_MAX)
            else:
                out[k] = plain(v, sub, depth + 1)
        return out
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list | tuple):
        return [plain(v, f"{path}[{i}]", depth + 1) for i, v in enumerate(value)]
    return as_real(value, _short(path))


def check_types(value: Any, path: str) -> None:
    """:func:`plain` without its result: raises as it does."""
    plain(value, path)
