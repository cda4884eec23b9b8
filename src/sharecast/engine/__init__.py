"""sharecast.engine: the compiled render engine (C++17, nanobind), built once at install.

One ray traversal (``csrc/loop.hpp``) templated on the sample arithmetic — float
compositing, fixed point mod q, fixed point over a packed pool, the float line integral
and the secret-shared X-ray sum (``csrc/arith.hpp``) — and on the value and opacity types
of a closed set (:data:`VALUE_DTYPES`; anything else is converted here, at the boundary, so
no new specialisation appears silently). Nothing is compiled when a process starts.

The kernels read the NamedTuples of :mod:`sharecast.render` (``OpacityGrids``, ``March``,
``RayCamera`` and an arithmetic's parameters) and check every array they index before they
run: dtypes, C-contiguity, the dense layout's strides or the brick table against the pool,
the block grids' shapes, a finite camera. A bad input is a ``ValueError``, never a read
outside an array.

Instruction sets: the kernels are compiled for a portable baseline and, on x86-64, also for
AVX2 and AVX-512 (``CMakeLists.txt``; never ``-march=native``); the best set this CPU runs
is chosen at import (:func:`isa`, :func:`isas`; ``SHARECAST_ISA=base|avx2|avx512`` or
:func:`set_isa` pick one). Every set gives the same bits (``tests/test_engine_isa.py``:
the golden images under each).

Threads: OpenMP, at most :func:`threads` (``SHARECAST_THREADS`` or :func:`set_threads`;
default: OpenMP's, i.e. ``OMP_NUM_THREADS`` or the cores). Idle threads wait passively
(``OMP_WAIT_POLICY=PASSIVE`` unless the environment sets a policy), so a process that is
not rendering takes no CPU from the others on the machine.
"""

from __future__ import annotations

import os

#: set before libgomp loads (it reads its environment once, when the extension is imported)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402

from . import _core  # noqa: E402

#: The value dtypes the kernels are compiled for; others are converted by :func:`values`.
VALUE_DTYPES = tuple(
    np.dtype(t) for t in (np.uint8, np.uint16, np.int16, np.int32, np.int64, np.float32, np.float64)
)

#: The names of the sample arithmetics the engine holds.
ARITHMETICS = ("float", "fixed", "packed", "raysum", "xray")


def set_threads(n: int | None) -> None:
    """Bound the engine's threads per render to ``n`` (``None`` or 0: OpenMP's default)."""
    _core.set_threads(0 if n is None else int(n))


def threads() -> int:
    """The number of threads a render uses now."""
    return int(_core.threads())


def values(a: np.ndarray, *, exact_float: bool = True) -> np.ndarray:
    """``a`` as the engine reads it: C-contiguous, of a dtype in :data:`VALUE_DTYPES`.

    Other dtypes become float64 (``exact_float``: every kernel converts each value to float64
    before it multiplies, so float64 ahead of time is the same arithmetic); bool → uint8.
    """
    arr = np.asarray(a)
    if arr.dtype == np.bool_:
        arr = arr.astype(np.uint8)
    elif arr.dtype not in VALUE_DTYPES:
        if not exact_float:
            raise ValueError(f"the engine does not read {arr.dtype} values")
        arr = arr.astype(np.float64)
    return np.ascontiguousarray(arr)


def build() -> str:
    """How the engine was built: the compiler and the OpenMP version (``_OPENMP``)."""
    return f"{_core.compiler}, OpenMP {_core.openmp}"


def isa() -> str:
    """The instruction set the kernels run with now (``base``, ``avx2`` or ``avx512``)."""
    return str(_core.isa())


def isas() -> list[str]:
    """The instruction sets this build holds and this CPU runs, best last."""
    return [str(s) for s in _core.isas()]


def set_isa(name: str) -> None:
    """Run the kernels with instruction set ``name`` (one of :func:`isas`)."""
    _core.set_isa(str(name))


def env_threads() -> int | None:
    """The thread count ``SHARECAST_THREADS`` names (``None`` when unset or empty)."""
    env = os.environ.get("SHARECAST_THREADS", "").strip()
    if not env:
        return None
    try:
        return int(env)
    except ValueError:
        raise ValueError(f"SHARECAST_THREADS must be a whole number, got {env!r}") from None


if (_env_threads := env_threads()) is not None:
    set_threads(_env_threads)

cast = _core.cast
plan = _core.plan
brick = _core.brick
composite = _core.composite
block_max = _core.block_max
chessboard = _core.chessboard

__all__ = [
    "ARITHMETICS",
    "VALUE_DTYPES",
    "block_max",
    "brick",
    "build",
    "isa",
    "isas",
    "set_isa",
    "cast",
    "chessboard",
    "composite",
    "env_threads",
    "plan",
    "set_threads",
    "threads",
    "values",
]
