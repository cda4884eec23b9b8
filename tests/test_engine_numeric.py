"""The boundary of the compiled numeric kernels (``sharecast.engine._numeric``): every entry
point refuses arrays of the wrong dtype, non-contiguous arrays and read-only outputs with an
exception, and arrays of the wrong size either raise or are read within their bounds."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from sharecast.engine import _numeric
from sharecast.sharing._robust import _tables

Q = 2_560_000_000_013
RNG = np.random.default_rng(0)


def _i(*shape: int, hi: int = Q) -> np.ndarray:
    return RNG.integers(0, hi, shape, dtype=np.int64)


def _u(*shape: int) -> np.ndarray:
    return RNG.integers(0, 2**40, shape, dtype=np.uint64)


def _calls() -> dict[str, tuple[Callable[..., object], list[object], set[int]]]:
    """name -> (kernel, valid arguments, indices of the output arguments)."""
    sub, oth, pc, pp, zc, zp = _tables((1, 2, 3, 4, 5), 3, Q)
    n = 40
    f64 = RNG.standard_normal((3, n))
    return {
        "addmod_flat": (_numeric.addmod_flat, [_i(n), _i(n), Q, np.empty(n, np.int64), False], {3}),
        "mulmod_flat": (_numeric.mulmod_flat, [_i(n), _i(n), Q, np.empty(n, np.int64)], {3}),
        "powmod_flat": (_numeric.powmod_flat, [_i(n), _i(n, hi=9), Q, np.empty(n, np.int64)], {3}),
        "invmod_flat": (_numeric.invmod_flat, [_i(n) + 1, Q, np.empty(n, np.int64)], {2}),
        "mulmod_const": (_numeric.mulmod_const, [_i(n), 5, 7, Q, np.empty(n, np.int64)], {4}),
        "accept": (
            _numeric.accept,
            [RNG.integers(0, 256, 6 * n, dtype=np.uint8), 6, 2**47, Q, np.empty(n, np.int64), 0],
            {4},
        ),
        "horner_fold": (_numeric.horner_fold, [_i(5, n), _i(5), _u(5), _i(n), Q], {0}),
        "lincomb": (_numeric.lincomb, [_i(3, n), _i(3), _u(3), Q, np.empty(n, np.int64)], {4}),
        "shamir_eval": (
            _numeric.shamir_eval,
            [_i(n), _i(2, n), _i(5), _u(5), Q, np.empty((5, n), np.int64)],
            {5},
        ),
        "robust_decode": (
            _numeric.robust_decode,
            [
                _i(5, n),
                sub,
                oth,
                pc,
                pp,
                zc,
                zp,
                1,
                Q,
                np.empty(n, np.int64),
                np.zeros((5, n), bool),
                np.zeros(n, bool),
            ],
            {9, 10, 11},
        ),
        "pack": (_numeric.pack, [_u(n) % 2**13, 13, 2**13 - 1, np.empty(9, np.uint64)], {3}),
        "unpack": (
            _numeric.unpack,
            [_u(8), np.zeros(2, np.uint64), 13, n, 2**13 - 1, np.empty(n, np.uint64)],
            {5},
        ),
        "mpvr_fused": (
            _numeric.mpvr_fused,
            [(_i(n), _i(n), _i(n)), _i(3), Q, 10**10, 256 * 10**10, np.empty(n, np.uint8)],
            {5},
        ),
        "mpvr_lincomb": (
            _numeric.mpvr_lincomb,
            [(_i(n), _i(n)), _i(2), _u(2), Q, np.empty(n, np.int64)],
            {4},
        ),
        "mpvr_colours": (_numeric.mpvr_colours, [_i(n), 10**10, Q, np.empty(n, np.uint8)], {3}),
        "rational": (
            _numeric.rational,
            [
                tuple(f64),
                f64[:, :3].copy(),
                np.ones(3),
                1.0,
                0.0,
                np.empty((3, n), np.uint8),
                False,
            ],
            {5},
        ),
        "fisher_yates": (
            _numeric.fisher_yates,
            [np.arange(n, dtype=np.int64), RNG.integers(0, 2**32, 2 * n, dtype=np.uint32)],
            {0},
        ),
        "rss_candidates": (
            _numeric.rss_candidates,
            [
                _i(n, hi=2000),
                _i(n, hi=100),
                _i(n, hi=2000),
                3,
                7,
                np.empty(n, np.int64),
                np.empty((n, 3), np.int64),
                np.empty((n, 3), np.int64),
                np.empty((n, 3), np.int64),
            ],
            {5, 6, 7, 8},
        ),
        "components": (
            _numeric.components,
            [_i(3, 4, 5, hi=3), np.arange(60, dtype=np.int64)],
            {1},
        ),
    }


CALLS = _calls()


def _wrong_dtype(a: np.ndarray) -> np.ndarray:
    return a.astype(np.int32 if a.dtype != np.int32 else np.int64)


def _strided(a: np.ndarray) -> np.ndarray:
    big = np.zeros(a.shape + (2,), dtype=a.dtype)
    big[..., 0] = a
    view = big[..., 0]  # same shape and values, not contiguous
    assert not view.flags.c_contiguous or a.size <= 1
    return view


def _arrays(args: list[object]) -> list[tuple[int, int | None]]:
    """(argument index, tuple index or None) of every array argument."""
    out: list[tuple[int, int | None]] = []
    for i, a in enumerate(args):
        if isinstance(a, np.ndarray):
            out.append((i, None))
        elif isinstance(a, tuple):
            out.extend((i, j) for j in range(len(a)))
    return out


def _replace(args: list[object], where: tuple[int, int | None], new: np.ndarray) -> list[object]:
    i, j = where
    out = list(args)
    if j is None:
        out[i] = new
    else:
        t = list(args[i])  # type: ignore[call-overload]
        t[j] = new
        out[i] = tuple(t)
    return out


def _get(args: list[object], where: tuple[int, int | None]) -> np.ndarray:
    i, j = where
    a = args[i] if j is None else args[i][j]  # type: ignore[index]
    assert isinstance(a, np.ndarray)
    return a


def _fresh(name: str) -> tuple[Callable[..., object], list[object], set[int]]:
    fn, args, outs = CALLS[name]
    return fn, [a.copy() if isinstance(a, np.ndarray) else a for a in args], outs


@pytest.mark.parametrize("name", sorted(CALLS))
def test_valid_call_runs(name: str) -> None:
    fn, args, _ = _fresh(name)
    fn(*args)


@pytest.mark.parametrize("name", sorted(CALLS))
def test_wrong_dtype_and_layout_refused(name: str) -> None:
    fn, args, outs = _fresh(name)
    for where in _arrays(args):
        a = _get(args, where)
        with pytest.raises((ValueError, TypeError)):
            fn(*_replace(args, where, _wrong_dtype(a)))
        if a.size > 1:
            with pytest.raises((ValueError, TypeError)):
                fn(*_replace(args, where, _strided(a)))
        if where[0] in outs:
            ro = a.copy()
            ro.flags.writeable = False
            with pytest.raises((ValueError, TypeError)):
                fn(*_replace(args, where, ro))


@pytest.mark.parametrize("name", sorted(CALLS))
def test_short_arrays_raise_or_stay_in_bounds(name: str) -> None:
    """One element fewer along the first axis, then an empty array: an exception, or a
    call that reads and writes within what it was given (it returns; a read outside would
    show under the engine's AddressSanitizer build, SHARECAST_ASAN)."""
    fn, args, _ = _fresh(name)
    for where in _arrays(args):
        a = _get(args, where)
        for short in (a[: max(0, a.shape[0] - 1)].copy(), a[:0].copy()):
            try:
                fn(*_replace(args, where, short))
            except (ValueError, TypeError):
                pass
