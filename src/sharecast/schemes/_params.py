"""The base of every scheme's public parameters, validated once when constructed.

Nothing here is secret: the parameters travel in every share file and manifest.  Each
scheme subclasses :class:`SchemeParams` with its own fields (``MPVRParams``: d, f, q;
``MSSSParams``: coef_min, coef_max, precision; ``RSSParams``: coef_min, coef_max, g) and
checks them in ``_validate``; this module checks what all share: integers,
``2 <= k <= n <= MAX_SHARES`` (k = 1 would hand the colour itself to every datacenter).

The same class reads and writes the wire format's parameter block (:meth:`to_wire`,
:meth:`from_wire`) and the JSON manifests (:meth:`to_dict`, :meth:`from_dict`), so the
rules are written once and the wire, the CLI and the network all ask them.
"""

from __future__ import annotations

import operator
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar, TypeVar

from ..errors import SharecastError
from ..render import DEFAULT_TAU
from ..wire import BadParameter

#: at most this many shares (x = 1..64)
MAX_SHARES = 64

P = TypeVar("P", bound="SchemeParams")

#: the one flat parameter layout of sharecast 0.1 (every scheme's fields in every dict):
#: manifests and stores written then are still read, keeping the scheme's own fields
_LEGACY_KEYS = frozenset({"d", "f", "q", "g", "coef_min", "coef_max", "precision"})


class ParameterError(SharecastError, ValueError):
    """Scheme parameters that cannot work; the message says which and why."""


@dataclass(frozen=True)
class SchemeParams(ABC):
    """The public parameters of one sharing of one volume (k of n, and the scheme's own).

    ``scheme`` (a class attribute) is the registered scheme's name; every other field is an
    integer and is validated in ``__post_init__``.
    """

    scheme: ClassVar[str]
    #: fields a wire header must carry (the others default)
    wire_required: ClassVar[tuple[str, ...]] = ()
    k: int
    n: int

    def __post_init__(self) -> None:
        try:
            for f in fields(self):
                object.__setattr__(self, f.name, operator.index(getattr(self, f.name)))
        except TypeError as exc:
            raise ParameterError(f"scheme parameters must be integers: {exc}") from None
        k, n = self.k, self.n
        if not (2 <= k <= n <= MAX_SHARES):
            why = " (k = 1 hands every datacenter the colour itself)" if k == 1 else ""
            raise ParameterError(f"need 2 <= k <= n <= {MAX_SHARES}, got k={k}, n={n}{why}")
        self._validate()

    @abstractmethod
    def _validate(self) -> None:
        """Check (and complete, e.g. choose q) the scheme's own fields."""

    # -- what the scheme's shares look like ---------------------------------------------

    @property
    @abstractmethod
    def channels(self) -> int:
        """Share values per voxel / pixel (3, or 1 for SR-RSS)."""

    @property
    @abstractmethod
    def volume_share_max(self) -> int:
        """Largest value a share volume can hold."""

    @property
    @abstractmethod
    def image_value_bits(self) -> int:
        """Bits per share-image value on the wire (b of the paper's 3bk + 8 / 4b + 8)."""

    @property
    def image_value_max(self) -> int | None:
        """Largest integer a share image may hold, or ``None`` when its values are floats."""
        return (1 << self.image_value_bits) - 1

    @property
    def tau(self) -> float:
        """Early-termination threshold the datacenters and the plain reference use."""
        return DEFAULT_TAU

    @property
    def max_samples(self) -> int | None:
        """The most samples per ray the scheme's error bound allows (``None``: no limit)."""
        return None

    @property
    def bits_per_pixel(self) -> int:
        """Bits a client receives per pixel: k images of C values at b bits + one 8-bit
        opacity, 3bk + 8 (SR-MPVR, SR-MSSS) or 4b + 8 (SR-RSS (3, 4, 5); DESIGN §1)."""
        return self.k * self.channels * self.image_value_bits + 8

    @property
    def overhead(self) -> float:
        """Data overhead against 32-bit RGBA server-side rendering: bits/32 − 1 (paper 7.2.2)."""
        return self.bits_per_pixel / 32 - 1

    @abstractmethod
    def describe(self) -> str:
        """One line for humans."""

    # -- copies and serialisation -------------------------------------------------------

    def with_(self: P, **kw: int) -> P:
        """A copy with some fields changed (re-validated)."""
        return replace(self, **kw)

    def own_fields(self) -> dict[str, int]:
        """The scheme's own fields (all but k and n)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("k", "n")}

    def to_dict(self) -> dict[str, Any]:
        """Plain dict with the scheme's name (JSON manifests, ``params.json``)."""
        return {"scheme": self.scheme, "k": self.k, "n": self.n, **self.own_fields()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SchemeParams:
        """Inverse of :meth:`to_dict` (any registered scheme); unknown keys are refused."""
        from ._registry import get_scheme

        rest = dict(d)
        name = rest.pop("scheme", None)
        target = get_scheme(str(name)).params_type if cls is SchemeParams else cls
        if cls is not SchemeParams and name not in (None, target.scheme):
            raise ParameterError(f"parameters of {name!r}, expected {target.scheme!r}")
        allowed = {f.name for f in fields(target)}
        if set(rest) - {"k", "n"} == _LEGACY_KEYS:
            rest = {key: v for key, v in rest.items() if key in allowed}
        extra = set(rest) - allowed
        if extra:
            raise ParameterError(f"unknown scheme parameter(s): {', '.join(sorted(extra))}")
        return target(**rest)

    def to_wire(self) -> dict[str, int]:
        """The public parameters as the wire header's parameter block carries them."""
        return self.own_fields()

    @classmethod
    def from_wire(cls: type[P], k: int, n: int, block: Mapping[str, object]) -> P:
        """Parameters from a wire header (k, n and its parameter block), validated.

        Fields in ``wire_required`` must be present, other missing fields take the class
        defaults, and unknown keys are ignored (callers may add their own); a field of the
        wrong type or an invalid combination raises
        :class:`sharecast.wire.BadParameter`, so a decoder raises only wire errors.
        """
        kw: dict[str, int] = {}
        for f in fields(cls):
            if f.name in ("k", "n") or f.name not in block:
                continue
            val = block[f.name]
            if isinstance(val, bool) or not isinstance(val, int):
                raise BadParameter(
                    f"{cls.scheme}: parameter {f.name!r} must be int, found {type(val).__name__}"
                )
            kw[f.name] = val
        missing = [key for key in cls.wire_required if key not in block]
        if missing:
            raise BadParameter(
                f"{cls.scheme} needs parameter {missing[0]!r}; found only {sorted(block)}"
            )
        try:
            return cls(k, n, **kw)
        except ParameterError as exc:
            raise BadParameter(f"{cls.scheme} parameters: {exc}") from None
