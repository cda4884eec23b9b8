"""The boundary of :mod:`sharecast.engine._numeric`, the compiled numeric kernels outside
the renderer (C++17, ``csrc/numeric/``): GF(q) arrays and rejection sampling
(:mod:`sharecast.field`), Shamir sharing and robust decoding (:mod:`sharecast.sharing`),
the client's fast recovery (:mod:`sharecast.schemes`), wire bit packing
(:mod:`sharecast.wire`) and the evaluation's shuffle and attack kernels
(:mod:`sharecast.eval`). They replace numba kernels one for one and give their results bit
for bit; nothing is compiled when a process starts.

Every Python wrapper passes arrays through :func:`need` (dtype, dimensions, C-contiguity,
writeability) before it calls a kernel, and the kernel checks dtypes, contiguity and sizes
again before it releases the GIL: a bad argument is an exception, never a read or a write
outside an array.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import DTypeLike

from . import _numeric

__all__ = ["_numeric", "need"]


def need(
    a: object, dtype: DTypeLike, ndim: int | None, name: str, *, writeable: bool = False
) -> np.ndarray:
    """``a`` itself if it is a C-contiguous numpy array of ``dtype`` with ``ndim``
    dimensions (None: any), writeable if asked; else ValueError (a caller's bug: the
    wrappers convert their inputs before they get here)."""
    want = np.dtype(dtype)
    if not isinstance(a, np.ndarray):
        raise ValueError(f"{name} must be a numpy array, got {type(a).__name__}")
    if a.dtype != want:
        raise ValueError(f"{name} must have dtype {want}, got {a.dtype}")
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s), got shape {a.shape}")
    if not a.flags.c_contiguous:
        raise ValueError(f"{name} must be C-contiguous")
    if writeable and not a.flags.writeable:
        raise ValueError(f"{name} must be writeable")
    return a
