"""The output layout, by name, in one place: the kernel's own name tables (``auv_gym._core``)
and the indices every Python path reads them with.

The column buffers that the kernel fills (``Kernel.step_cols``, ``reset_all_cols``) hold
``info[k]`` = :data:`INFO_NAMES`\\ ``[k]`` and ``flags[k]`` = :data:`FLAG_NAMES`\\ ``[k]``;
``Kernel.step_fresh`` returns ``(obs, reward, *flags rows, *info rows)``. The info dict of every
env (:class:`~auv_gym.TrackingEnv`, the native vector env, the SB3 adapter) holds
:data:`INFO_KEYS`: the info values, then the flags that are not the step's own
``terminated``/``truncated`` (:data:`INFO_FLAGS`). Nothing here is written as a literal index.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from auv_gym import _core

__all__ = [
    "CONTEXT_DIM",
    "DIVERGED",
    "EXT_NAMES",
    "FLAG_NAMES",
    "INFO_FLAGS",
    "INFO_KEYS",
    "INFO_NAMES",
    "INT_NAMES",
    "LOST_TRACK",
    "OBS_DIM",
    "OBS_NAMES",
    "OBS_WIDTHS",
    "POS_ERROR",
    "STEP_FLAGS",
    "TAU_R",
    "TAU_U",
    "TERMINATED",
    "TRUNCATED",
    "flag_index",
    "info_dict_builder",
    "info_index",
    "info_sources",
]

#: The base observation's components (17).
OBS_NAMES: tuple[str, ...] = tuple(_core.OBS_NAMES)
#: The components the extended observation (``-v1``) appends to the base one (10).
EXT_NAMES: tuple[str, ...] = tuple(_core.EXT_NAMES)
#: The components the integral observation (``-v3``) appends to the extended one (4): the
#: integral of the body-frame error (with anti-windup) and the previous body-frame error.
INT_NAMES: tuple[str, ...] = tuple(_core.INT_NAMES)
OBS_DIM: int = int(_core.OBS_DIM)
#: The observation widths of the layouts, without the randomisation context: base (``-v0``),
#: extended (``-v1``, ``-v2``) and integral (``-v3``); each is a prefix of the next.
OBS_WIDTHS: tuple[int, ...] = (OBS_DIM, OBS_DIM + len(EXT_NAMES), OBS_DIM + len(EXT_NAMES) + len(INT_NAMES))
CONTEXT_DIM: int = int(_core.CONTEXT_DIM)
#: The rows of the info column buffer (float64).
INFO_NAMES: tuple[str, ...] = tuple(_core.INFO_NAMES)
#: The rows of the flag column buffer (bool).
FLAG_NAMES: tuple[str, ...] = tuple(_core.FLAG_NAMES)
#: The flags a step returns itself; the others go into the info dict.
STEP_FLAGS: tuple[str, str] = ("terminated", "truncated")
#: The flags that the info dict carries.
INFO_FLAGS: tuple[str, ...] = tuple(f for f in FLAG_NAMES if f not in STEP_FLAGS)
#: The keys of every env's info dict, in order: the info values, then :data:`INFO_FLAGS`.
INFO_KEYS: tuple[str, ...] = (*INFO_NAMES, *INFO_FLAGS)


def _row(names: tuple[str, ...], name: str, what: str) -> int:
    try:
        return names.index(name)
    except ValueError:
        raise KeyError(f"{name!r} is not {what}: expected one of {list(names)}") from None


def info_index(name: str) -> int:
    """The row of ``name`` in the info column buffer.

    Raises:
        KeyError: not one of :data:`INFO_NAMES`.
    """
    return _row(INFO_NAMES, name, "an info column")


def flag_index(name: str) -> int:
    """The row of ``name`` in the flag column buffer.

    Raises:
        KeyError: not one of :data:`FLAG_NAMES`.
    """
    return _row(FLAG_NAMES, name, "a flag column")


def info_sources() -> tuple[tuple[str, bool, int], ...]:
    """For each of :data:`INFO_KEYS`, in order: ``(key, is a flag, row)`` -- the buffer
    (flags or info) and the row that the key is read from."""
    return tuple((k, k in INFO_FLAGS, flag_index(k) if k in INFO_FLAGS else info_index(k)) for k in INFO_KEYS)


def info_dict_builder(positions: Sequence[int]) -> Callable[[Sequence[Any], Any], dict[str, Any]]:
    """A function ``f(values, mask)`` giving the vector env's info dict: for each key ``k`` of
    :data:`INFO_KEYS` (``i``-th), ``k: values[positions[i]]`` then ``"_" + k: mask``, in that
    order (as Gymnasium's vector envs lay them out).

    It is a dict display compiled once from the names, so a step pays what a literal dict costs
    (a loop over the keys costs a third of a small batch's step).
    """
    if len(positions) != len(INFO_KEYS) or not all(isinstance(p, int) and p >= 0 for p in positions):
        raise ValueError(f"positions must be {len(INFO_KEYS)} indices >= 0, got {list(positions)!r}")
    items = ", ".join(f"{k!r}: values[{int(p)}], {'_' + k!r}: mask" for k, p in zip(INFO_KEYS, positions, strict=True))
    build: Callable[[Sequence[Any], Any], dict[str, Any]] = eval(f"lambda values, mask: {{{items}}}")
    return build


TAU_U: int = info_index("tau_u")
TAU_R: int = info_index("tau_r")
POS_ERROR: int = info_index("pos_error")
TERMINATED: int = flag_index("terminated")
TRUNCATED: int = flag_index("truncated")
DIVERGED: int = flag_index("diverged")
LOST_TRACK: int = flag_index("lost_track")
