"""A DICOM series read slice by slice: :class:`LazyDicomSlices`, the ``data`` of a
:class:`Volume` from ``read_dicom(..., lazy=True)``.

It stands for the array ``data[z, y, x]`` that :func:`sharecast.volume.read_dicom` would
build — slices in the same order, ``v = RescaleSlope·stored + RescaleIntercept`` with the
same result type (integer slope and intercept: the smallest integer type holding the
whole series' range, found in one pass over the slices at open; otherwise float32) — but
holds only the slices' headers: ``data[z0:z1]`` (and any index whose first item is a
z slice or integer) decodes just those slices from their files, so a slab source reads
the series a slab at a time.  ``np.asarray(data)`` reads everything.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ._common import apply_rescale, to_native

__all__ = ["LazyDicomSlices"]


def _decode(ds: Any) -> np.ndarray:
    """The stored pixels of one single-frame slice, decoded afresh from its file (the
    header ``ds`` is read with deferred pixel data and keeps nothing)."""
    import pydicom

    arr: np.ndarray = pydicom.dcmread(ds.filename).pixel_array
    return arr


class LazyDicomSlices:
    """The rescaled slices of a series, decoded on demand (see the module docstring).

    Attributes: ``shape`` ``(nz, ny, nx)``, ``dtype`` (the rescaled values'),
    ``stored_dtype``, ``ndim`` (3), ``size``, ``x_reversed`` (index x read reversed,
    :meth:`reversed_x`).
    """

    def __init__(
        self,
        datasets: Sequence[Any],
        slopes: np.ndarray,
        intercepts: np.ndarray,
        *,
        shape: tuple[int, int] | None = None,
    ) -> None:
        self._ds = list(datasets)
        self._slopes = np.asarray(slopes, dtype=np.float64)
        self._inters = np.asarray(intercepts, dtype=np.float64)
        self.uniform = bool(
            np.all(self._slopes == self._slopes[0]) and np.all(self._inters == self._inters[0])
        )
        self.x_reversed = False
        lo: int | None = None
        hi: int | None = None
        first = None
        for ds in self._ds:  # one pass: the stored type and range (for the result type)
            a = _decode(ds)
            if first is None:
                first = a
            if a.dtype.kind in "iu" and a.size:
                mn, mx = int(a.min()), int(a.max())
                lo = mn if lo is None else min(lo, mn)
                hi = mx if hi is None else max(hi, mx)
        assert first is not None
        self.stored_dtype = first.dtype
        self._range = None if lo is None or hi is None else (lo, hi)
        ny, nx = first.shape if shape is None else shape
        self.shape = (len(self._ds), int(ny), int(nx))
        self.dtype = self._rescaled(first[:1, :1][None], 0).dtype

    ndim = 3

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1] * self.shape[2]

    def __len__(self) -> int:
        return self.shape[0]

    def reversed_x(self) -> LazyDicomSlices:
        """The same slices with index x reversed (``data[:, :, ::-1]``), still lazy."""
        out = object.__new__(LazyDicomSlices)
        out.__dict__.update(self.__dict__)
        out.x_reversed = not self.x_reversed
        return out

    def _rescaled(self, stack: np.ndarray, z0: int) -> np.ndarray:
        """``stack`` (planes ``z0, z0 + 1, …``) rescaled as :func:`read_dicom` does."""
        if self.uniform:
            return apply_rescale(stack, self._slopes[0], self._inters[0], stored_range=self._range)
        sl = self._slopes[z0 : z0 + len(stack), None, None]
        it = self._inters[z0 : z0 + len(stack), None, None]
        out: np.ndarray = (stack.astype(np.float64) * sl + it).astype(np.float32)
        return out

    def _planes(self, zs: range) -> np.ndarray:
        ny, nx = self.shape[1:]
        if len(zs) == 0:
            return np.empty((0, ny, nx), dtype=self.dtype)
        if zs.step == 1:
            stack = np.stack([_decode(self._ds[z]) for z in zs])
            out = self._rescaled(stack, zs.start)
        else:
            out = np.stack([self._rescaled(_decode(self._ds[z])[None], z)[0] for z in zs])
        if self.x_reversed:
            out = out[:, :, ::-1]
        return to_native(np.ascontiguousarray(out))

    def __getitem__(self, key: Any) -> np.ndarray:
        rest: tuple[Any, ...] = ()
        if isinstance(key, tuple):
            if not key:
                key = slice(None)
            else:
                key, rest = key[0], key[1:]
        if key is Ellipsis:
            key, rest = slice(None), (Ellipsis, *rest)
        nz = self.shape[0]
        if isinstance(key, slice):
            planes = self._planes(range(*key.indices(nz)))
            rest = (slice(None), *rest) if rest else rest
        elif isinstance(key, int | np.integer):
            z = int(key) + nz if int(key) < 0 else int(key)
            if not 0 <= z < nz:
                raise IndexError(f"slice {int(key)} outside 0..{nz - 1}")
            planes = self._planes(range(z, z + 1))[0]
        else:
            raise TypeError("a lazy DICOM volume is indexed by a z slice or integer first")
        out: np.ndarray = planes[rest] if rest else planes
        return out

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        out = self[:]
        return out if dtype is None else out.astype(dtype)

    def min(self) -> Any:
        return min(self[z : z + 1].min() for z in range(self.shape[0]))

    def max(self) -> Any:
        return max(self[z : z + 1].max() for z in range(self.shape[0]))
