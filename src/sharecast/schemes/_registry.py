"""The registry of schemes: :func:`register`, :func:`get_scheme`, :func:`schemes`."""

from __future__ import annotations

from typing import Any, TypeVar

from .. import wire
from ._params import ParameterError
from ._scheme import Scheme

S = TypeVar("S", bound=Scheme[Any])

_SCHEMES: dict[str, Scheme[Any]] = {}


def register(scheme: S) -> S:
    """Make ``scheme`` known by its name (and its wire code to the wire format); returns it.

    A new scheme calls this once, when its module is imported.
    """
    old = _SCHEMES.get(scheme.name)
    if old is not None and old is not scheme:
        raise ParameterError(f"a scheme named {scheme.name!r} is already registered")
    try:
        wire.register_format(scheme)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    _SCHEMES[scheme.name] = scheme
    return scheme


def unregister(name: str) -> None:
    """Forget a scheme (tests that register one of their own)."""
    from ..wire._formats import unregister_format

    _SCHEMES.pop(name, None)
    unregister_format(name)


def get_scheme(name: str) -> Scheme[Any]:
    """The registered scheme called ``name`` (``"mpvr"``, ``"msss"``, ``"rss"``, ...)."""
    try:
        return _SCHEMES[name]
    except KeyError:
        raise ParameterError(
            f"unknown scheme {name!r}: choose one of {', '.join(_SCHEMES)}"
        ) from None


def schemes() -> tuple[Scheme[Any], ...]:
    """Every registered scheme, in registration order (SR-MPVR, SR-MSSS, SR-RSS first)."""
    return tuple(_SCHEMES.values())
