"""The three secure schemes behind one interface (DESIGN §1, paper §6).

::

    from sharecast.schemes import default_params, share_volume, render_share, recover
    params = default_params("mpvr")                 # (3, 5), d = 4, f = 6, q = 2560000000013
    shares = share_volume(rgba, params)             # n ShareVolume, opacity in each
    images = [render_share(s, camera) for s in shares[:3]]   # at the datacenters
    result = recover(images)                        # any >= k; with more, verified
    result.rgb, result.alpha, result.summary()

``share_volume`` / ``render_share`` / ``recover`` dispatch on ``params.scheme`` to
:mod:`.mpvr`, :mod:`.msss` and :mod:`.rss`; :mod:`.files` converts to and from the
wire format of :mod:`sharecast.wire`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from ..classify import RGBAVolume
from ..render import Camera, PreparedOpacity
from . import mpvr, msss, rss
from ._params import (
    DEFAULT_MSSS_PRECISION,
    DEFAULT_RSS_G,
    SCHEMES,
    ParameterError,
    SchemeParams,
    default_params,
)
from ._types import (
    IncompatibleShares,
    InsufficientShares,
    Recovery,
    SchemeError,
    ShareImage,
    ShareVolume,
)

_IMPL = {"mpvr": mpvr, "msss": msss, "rss": rss}
NAMES = {"mpvr": "SR-MPVR", "msss": "SR-MSSS", "rss": "SR-RSS"}


def share_volume(
    rgba: RGBAVolume,
    params: SchemeParams,
    *,
    volume_id: str = "volume",
    progress: Callable[[float], None] | None = None,
) -> list[ShareVolume]:
    """Owner: the n share volumes of a pre-classified volume (H(V) of the paper)."""
    return _IMPL[params.scheme].share_volume(rgba, params, volume_id=volume_id, progress=progress)


def render_share(
    sv: ShareVolume,
    camera: Camera,
    *,
    step: float | None = None,
    prepared: PreparedOpacity | None = None,
    with_opacity: bool = True,
    view_id: str = "",
) -> ShareImage:
    """Datacenter: the share image of one view (R(H(V)))."""
    return _IMPL[sv.params.scheme].render_share(
        sv, camera, step=step, prepared=prepared, with_opacity=with_opacity, view_id=view_id
    )


def recover(images: Sequence[ShareImage], *, verify: bool = True) -> Recovery:
    """Client: the image from any >= k share images (H^-1), checked when more arrive."""
    imgs = [im for im in images if im is not None]
    if not imgs:
        raise InsufficientShares("no share images to recover from")
    return _IMPL[imgs[0].params.scheme].recover(imgs, verify=verify)


__all__ = [
    "DEFAULT_MSSS_PRECISION",
    "DEFAULT_RSS_G",
    "NAMES",
    "SCHEMES",
    "IncompatibleShares",
    "InsufficientShares",
    "ParameterError",
    "Recovery",
    "SchemeError",
    "SchemeParams",
    "ShareImage",
    "ShareVolume",
    "default_params",
    "recover",
    "render_share",
    "share_volume",
]
