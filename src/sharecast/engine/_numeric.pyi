# Type stub of the compiled module sharecast.engine._numeric (csrc/numeric/).
from collections.abc import Sequence

import numpy as np

def addmod_flat(a: np.ndarray, b: np.ndarray, q: int, out: np.ndarray, sub: bool) -> None: ...
def mulmod_flat(a: np.ndarray, b: np.ndarray, q: int, out: np.ndarray) -> None: ...
def powmod_flat(a: np.ndarray, e: np.ndarray, q: int, out: np.ndarray) -> int: ...
def invmod_flat(a: np.ndarray, q: int, out: np.ndarray) -> int: ...
def mulmod_const(a: np.ndarray, c: int, c_pre: int, q: int, out: np.ndarray) -> int: ...
def accept(buf: np.ndarray, w: int, limit_m1: int, m: int, out: np.ndarray, pos: int) -> int: ...
def horner_fold(
    acc: np.ndarray, xs: np.ndarray, xs_pre: np.ndarray, add: np.ndarray, q: int
) -> None: ...
def lincomb(
    ys: np.ndarray, coeffs: np.ndarray, pre: np.ndarray, q: int, out: np.ndarray
) -> int: ...
def shamir_eval(
    secret: np.ndarray,
    coeffs: np.ndarray,
    xs: np.ndarray,
    xs_pre: np.ndarray,
    q: int,
    out: np.ndarray,
) -> None: ...
def robust_decode(
    ys: np.ndarray,
    subsets: np.ndarray,
    others: np.ndarray,
    pc: np.ndarray,
    pp: np.ndarray,
    zc: np.ndarray,
    zp: np.ndarray,
    e: int,
    q: int,
    values: np.ndarray,
    wrong: np.ndarray,
    uncorr: np.ndarray,
) -> int: ...
def pack(vals: np.ndarray, width: int, maxval: int, out: np.ndarray) -> int: ...
def unpack(
    main: np.ndarray, tail: np.ndarray, width: int, count: int, maxval: int, out: np.ndarray
) -> int: ...
def mpvr_fused(
    ys: Sequence[np.ndarray], lam: np.ndarray, q: int, scale: int, limit: int, out: np.ndarray
) -> tuple[int, int]: ...
def mpvr_lincomb(
    ys: Sequence[np.ndarray], lam: np.ndarray, lam_pre: np.ndarray, q: int, acc: np.ndarray
) -> int: ...
def mpvr_colours(acc: np.ndarray, scale: int, limit: int, out: np.ndarray) -> int: ...
def rational(
    ys: Sequence[np.ndarray],
    nums: np.ndarray,
    den: np.ndarray,
    scale: float,
    offset: float,
    out: np.ndarray,
    fused: bool,
) -> None: ...
def nonfinite_count(ys: Sequence[np.ndarray]) -> int: ...
def fisher_yates(out: np.ndarray, words: np.ndarray) -> bool: ...
def rss_candidates(
    e: np.ndarray,
    u_lo: np.ndarray,
    u_hi: np.ndarray,
    s: int,
    t: int,
    count: np.ndarray,
    guess: np.ndarray,
    cmin: np.ndarray,
    cmax: np.ndarray,
) -> None: ...
def components(values: np.ndarray, parent: np.ndarray) -> None: ...
