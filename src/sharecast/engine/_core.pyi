# Type stub of the compiled engine (engine/csrc/module.cpp). Arrays are numpy arrays; the
# NamedTuples are those of sharecast.render (OpacityGrids, RayCamera, March, params).
from typing import Any

import numpy as np

compiler: str
openmp: int

def cast(
    arith: str,
    values: np.ndarray,
    grids: Any,
    cam: Any,
    march: Any,
    params: Any,
    seg_shift: int,
    out_c: np.ndarray,
    out_a: np.ndarray,
) -> None: ...
def plan(
    grids: Any,
    cam: Any,
    march: Any,
    comp: bool,
    shift: int,
    counts: np.ndarray,
    ray0: int,
    seg_n: np.ndarray,
    seg_b: np.ndarray,
    seg_t: np.ndarray,
    seg_i0: np.ndarray,
    seg_i1: np.ndarray,
    out_a: np.ndarray,
    /,
) -> bool: ...
def brick(
    arith: str,
    values: np.ndarray,
    alpha: np.ndarray,
    origin: np.ndarray,
    shape: np.ndarray,
    brk: np.ndarray,
    shift: int,
    cam: Any,
    march: Any,
    params: Any,
    pix: np.ndarray,
    t_entry: np.ndarray,
    i0: np.ndarray,
    i1: np.ndarray,
    out: np.ndarray,
    /,
) -> bool: ...
def composite(
    arith: str, params: Any, ptr: np.ndarray, parts: np.ndarray, out: np.ndarray, /
) -> None: ...
def block_max(
    out: np.ndarray,
    alpha: np.ndarray,
    lut: np.ndarray,
    oz: int,
    oy: int,
    ox: int,
    nz: int,
    ny: int,
    nx: int,
    shift: int,
    /,
) -> None: ...
def chessboard(occ: np.ndarray, cap: int, out: np.ndarray, /) -> None: ...
def set_threads(n: int, /) -> None: ...
def threads() -> int: ...
def isa() -> str: ...
def isas() -> list[str]: ...
def set_isa(name: str, /) -> None: ...
