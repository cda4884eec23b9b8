"""The secure schemes, one :class:`Scheme` object each, behind one registry (DESIGN §1, §2).

::

    from sharecast.schemes import get_scheme
    mpvr = get_scheme("mpvr")                       # SR-MPVR; also "msss", "rss"
    params = mpvr.params()                          # MPVRParams: (3, 5), d = 4, f = 6, q = …
    shares = mpvr.share_volume(rgba, params)        # n ShareVolume, opacity in each
    images = [mpvr.render_share(s, camera) for s in shares[:3]]   # at the datacenters
    result = mpvr.recover(images)                   # any >= k; with more, verified
    result.rgb, result.alpha, result.summary()

A scheme object (:class:`Scheme`) has a ``name`` (``"mpvr"``), a ``display_name``
(``"SR-MPVR"``), a parameter class (:class:`MPVRParams`, :class:`MSSSParams`,
:class:`RSSParams`, each a :class:`SchemeParams` that validates itself once), share
creation, share rendering and recovery, what one share ``reveals``, and its layout on the
wire; the parameters know the wire bit width (``image_value_bits``), the
``bits_per_pixel`` (3bk + 8 / 4b + 8) and the ``overhead`` (bits/32 − 1).  A new scheme
subclasses :class:`Scheme` and calls :func:`register`; :func:`get_scheme` and
:func:`schemes` find it, and the CLI, the network and the wire format ask it.

:mod:`.stream` is the owner's bounded-memory path: :func:`~.stream.share_slabs` shares
z-slabs brick by brick (each scheme's :meth:`Scheme.share_secrets`) into sparse share
files (wire version 2), only the bricks the public opacity makes present.

:func:`share_volume`, :func:`render_share`, :func:`recover` and :func:`default_params`
dispatch on the parameters' (or images') scheme, for callers that hold parameters rather
than a scheme.  :mod:`.files` converts to and from the wire format of
:mod:`sharecast.wire`; :mod:`.preview` draws share images.

Public API: :class:`Scheme`, :func:`register`, :func:`get_scheme`, :func:`schemes`;
:class:`SchemeParams`, :class:`MPVRParams`, :class:`MSSSParams`, :class:`RSSParams`,
:class:`XRayParams` (the fully hidden ray-sum mode, :mod:`.xray`: the owner's
:class:`MuVolume` of attenuations in, an :class:`XRayRecovery` with the linear ray sum out);
:class:`ShareVolume`, :class:`ShareImage`, :class:`Recovery` (with its :class:`Guarantee`,
:class:`Level`; policy :func:`safe_correction`), :func:`view_digest`; :func:`default_params`,
:func:`share_volume`, :func:`render_share`, :func:`recover`; the errors
:class:`SchemeError`, :class:`InsufficientShares`, :class:`IncompatibleShares`,
:class:`ParameterError`; ``SCHEMES`` and ``NAMES``, the paper's three schemes and their
display names.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from ..render import DEFAULT_OPTIONS, ViewOptions
from ._common import view_digest
from ._guarantee import Guarantee, Level, safe_correction
from ._params import ParameterError, SchemeParams
from ._registry import get_scheme, register, schemes
from ._scheme import Scheme
from ._types import (
    IncompatibleShares,
    InsufficientShares,
    Recovery,
    SchemeError,
    ShareImage,
    ShareVolume,
)
from .mpvr import MPVRParams
from .msss import MSSSParams
from .rss import RSSParams
from .xray import MuVolume, XRayParams, XRayRecovery

if TYPE_CHECKING:
    from ..classify import RGBAVolume
    from ..field._random import Randomness
    from ..render import Camera, PreparedOpacity

#: the paper's three schemes, in its order (the evaluation reproduces them), and their
#: display names; :func:`schemes` lists every registered scheme
SCHEMES = ("mpvr", "msss", "rss")
NAMES = {s: get_scheme(s).display_name for s in SCHEMES}


def default_params(
    scheme: str, k: int | None = None, n: int | None = None, **kw: int
) -> SchemeParams:
    """The scheme's default parameters with any field changed: ``get_scheme(scheme).params``
    (SR-MPVR and SR-MSSS (3, 5); SR-RSS (3, 4, 5))."""
    p: SchemeParams = get_scheme(scheme).params(k, n, **kw)
    return p


def share_volume(
    rgba: RGBAVolume | MuVolume,
    params: SchemeParams,
    *,
    volume_id: str = "volume",
    progress: Callable[[float], None] | None = None,
    randomness: Randomness | None = None,
) -> list[ShareVolume]:
    """Owner: the n share volumes of a pre-classified volume (H(V) of the paper), or of
    a :class:`~sharecast.schemes.xray.MuVolume` for the ``xray`` scheme.

    ``randomness``: tests only (``sharecast.field._random.SeededRandomness``, to compare
    with streamed sharing); production leaves it None (the CSPRNG)."""
    s: Scheme[Any] = get_scheme(params.scheme)
    kw: dict[str, Any] = {} if randomness is None else {"randomness": randomness}
    return s.share_volume(rgba, params, volume_id=volume_id, progress=progress, **kw)  # type: ignore[arg-type]


def render_share(
    sv: ShareVolume,
    camera: Camera,
    *,
    step: float | None = None,
    prepared: PreparedOpacity | None = None,
    with_opacity: bool = True,
    view_id: str = "",
    options: ViewOptions = DEFAULT_OPTIONS,
) -> ShareImage:
    """Datacenter: the share image of one view (R(H(V))) with the view-time controls
    ``options`` (crop, clip, opacity, jitter, τ: public, so identical to the plain
    render's; :class:`sharecast.render.ViewOptions`).

    A plug-in scheme written before view-time controls (no ``options`` parameter) still
    works with the default options; given other options, it fails loudly (TypeError)."""
    kw: dict[str, Any] = {} if options == DEFAULT_OPTIONS else {"options": options}
    return get_scheme(sv.params.scheme).render_share(
        sv,
        camera,
        step=step,
        prepared=prepared,
        with_opacity=with_opacity,
        view_id=view_id,
        **kw,
    )


def recover(
    images: Sequence[ShareImage], *, verify: bool = True, correct: int | None = None
) -> Recovery:
    """Client: the image from any >= k share images (H^-1), checked when more arrive.

    ``correct``: correction radius t (default the coalition-safe max(0, r − 2k + 1) of
    :mod:`._guarantee`; larger values are an explicit assumption that at most t
    datacenters are faulty, and the result says so).  The result's ``guarantee`` states
    what it guarantees.  Images of different volumes, sharings or views raise
    :class:`IncompatibleShares`.
    """
    imgs = [im for im in images if im is not None]
    if not imgs:
        raise InsufficientShares("no share images to recover from")
    scheme = get_scheme(imgs[0].params.scheme)
    if correct is None:
        return scheme.recover(imgs, verify=verify)
    return scheme.recover(imgs, verify=verify, correct=correct)


__all__ = [
    "Guarantee",
    "IncompatibleShares",
    "InsufficientShares",
    "Level",
    "MPVRParams",
    "MSSSParams",
    "NAMES",
    "ParameterError",
    "RSSParams",
    "Recovery",
    "SCHEMES",
    "Scheme",
    "SchemeError",
    "SchemeParams",
    "ShareImage",
    "ShareVolume",
    "MuVolume",
    "XRayParams",
    "XRayRecovery",
    "default_params",
    "get_scheme",
    "recover",
    "register",
    "render_share",
    "safe_correction",
    "schemes",
    "share_volume",
    "view_digest",
]
