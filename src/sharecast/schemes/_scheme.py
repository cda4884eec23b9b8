"""The contract every scheme meets: one :class:`Scheme` object per scheme.

A scheme is a parameter class (a :class:`SchemeParams` subclass that validates itself) and
an object that shares a pre-classified volume, renders one share volume into a share
image, recovers the image from share images, and says how its values are laid out on the
wire (:class:`sharecast.wire.SchemeFormat`).  Registering the object
(:func:`sharecast.schemes.register`) makes it known to :func:`get_scheme`, the CLI, the
network service and the wire format; nothing outside ``schemes/`` names a scheme.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar, Generic

import numpy as np

from ..classify import RGBAVolume
from ..field import uniform_below
from ..field._random import Randomness
from ..render import DEFAULT_OPTIONS, Camera, PreparedOpacity, ViewOptions
from ..wire import Kind, ValueEncoding, ValueLayout
from ._params import P, ParameterError, SchemeParams
from ._types import Recovery, ShareImage, ShareVolume


class Scheme(ABC, Generic[P]):
    """One secret-sharing scheme for pre-classified volume rendering.

    Class attributes: ``name`` (``"mpvr"``), ``display_name`` (``"SR-MPVR"``),
    ``wire_code`` (the wire header's scheme byte), ``params_type`` (the parameter class),
    ``reveals`` (what one share image or share volume tells its holder, one public
    sentence), ``corrects`` (whether extra shares correct and name a wrong share, not only
    detect it), ``default_k`` / ``default_n``.
    """

    name: ClassVar[str]
    display_name: ClassVar[str]
    wire_code: ClassVar[int]
    params_type: type[P]
    reveals: ClassVar[str]
    corrects: ClassVar[bool] = False
    default_k: ClassVar[int] = 3
    default_n: ClassVar[int] = 5
    #: True: the owner shares a pre-classified RGBA volume (public opacity); False: the
    #: scheme maps the scalar volume itself and has no opacity (``xray``)
    pre_classified: ClassVar[bool] = True

    def __repr__(self) -> str:
        return f"<Scheme {self.name} ({self.display_name})>"

    # -- parameters ---------------------------------------------------------------------

    def params(self, k: int | None = None, n: int | None = None, **kw: int) -> P:
        """Validated parameters: the scheme's defaults, with any field given changed."""
        return self.params_type(
            self.default_k if k is None else k, self.default_n if n is None else n, **kw
        )

    def check(self, params: SchemeParams) -> P:
        """``params`` if they are this scheme's, else :class:`ParameterError`."""
        if not isinstance(params, self.params_type):
            raise ParameterError(
                f"{self.display_name} needs {self.params_type.__name__}, "
                f"got {type(params).__name__}"
            )
        return params

    # -- the three parties --------------------------------------------------------------

    @abstractmethod
    def share_volume(
        self,
        rgba: RGBAVolume,
        params: P,
        *,
        volume_id: str = "volume",
        progress: Callable[[float], None] | None = None,
    ) -> list[ShareVolume]:
        """Owner: the n share volumes of a pre-classified volume (H(V) of the paper)."""

    @abstractmethod
    def render_share(
        self,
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
        render's; :class:`sharecast.render.ViewOptions`)."""

    @abstractmethod
    def recover(
        self, images: Sequence[ShareImage], *, verify: bool = True, correct: int | None = None
    ) -> Recovery:
        """Client: the image from any >= k share images (H^-1), checked when more arrive.

        ``correct``: the correction radius t (default: the coalition-safe
        max(0, r − 2k + 1), :mod:`._guarantee`; more is an explicit assumption).  A scheme
        written before ``correct`` existed may omit the argument: :func:`recover` passes it
        only when given.
        """

    def share_secrets(
        self, secrets: np.ndarray, ids: np.ndarray, params: P, randomness: Randomness
    ) -> np.ndarray:
        """Owner, one block of voxels: the n shares ``(n, m, channels)`` (in
        :meth:`volume_dtype`) of ``secrets`` ``(m, 3)`` uint8 colours (``xray``: ``(m, 1)``
        μ^(d)), the voxels numbered ``ids`` (their C-order numbers in the whole volume),
        coefficients from ``randomness`` (production: the CSPRNG; keyed by the numbers
        only under the test hook, so whole-volume and brick-by-brick sharing agree).

        Streamed sharing (:mod:`sharecast.schemes.stream`) calls it brick by brick; a
        scheme without it cannot be streamed (NotImplementedError)."""
        raise NotImplementedError(f"{self.display_name} cannot share brick by brick")

    def warm_up_input(self, rgba: RGBAVolume, params: P) -> Any:
        """What :meth:`share_volume` takes, for a tiny pre-classified ``rgba`` (datacenters
        warm their kernels with it): ``rgba`` itself unless the scheme shares something
        else (``xray``: an attenuation volume of the same box)."""
        return rgba

    # -- values -------------------------------------------------------------------------

    @abstractmethod
    def volume_dtype(self, params: P) -> np.dtype[Any]:
        """The dtype :meth:`share_volume` stores share values in."""

    def image_dtype(self, params: P) -> np.dtype[Any]:
        """The dtype of share-image values (int64 for integer values)."""
        if params.image_value_max is None:
            return np.dtype(np.float32 if params.image_value_bits == 32 else np.float64)
        return np.dtype(np.int64)

    def random_values(self, im: ShareImage, shape: tuple[int, ...]) -> np.ndarray:
        """Values uniform over what a share image of ``im``'s sharing may hold (CSPRNG):
        integers on [0, image_value_max], floats on [0, max(1, max value of ``im``))."""
        top = im.params.image_value_max
        if top is None:
            hi = max(1.0, float(np.max(im.values)) if im.values.size else 1.0)
            u = uniform_below(shape, 2**53).astype(np.float64) * 2.0**-53
            return np.asarray(u * hi, dtype=im.values.dtype)
        return uniform_below(shape, top + 1)

    def add_colour_offset(self, im: ShareImage, delta: Sequence[np.ndarray]) -> np.ndarray:
        """``im``'s values plus the shares of a colour offset with no random part: the
        (H, W) integer offsets ``delta`` (R, G, B) shared exactly, so every k-subset
        recovers the colour plus ``delta`` (a consistent tampering, or a test)."""
        raise NotImplementedError(f"{self.display_name} does not share colour offsets")

    def preview(self, im: ShareImage) -> np.ndarray:
        """uint8 (H, W, 3) picture of a share image: values scaled to the image's maximum,
        one channel shown as grey; pixels the ray missed stay black (opacity is public)."""
        v = im.values.astype(np.float64)
        top = float(v.max()) if v.size and v.max() > 0 else 1.0
        return _to_rgb(v / top * 255.0)

    # -- wire format (sharecast.wire.SchemeFormat) --------------------------------------

    def layout(self, kind: Kind, params: P) -> ValueLayout:
        """How share values of ``kind`` are laid out for ``params``.

        Default: volumes as unsigned integers up to ``volume_share_max`` (width its bit
        length unless the caller asks another); images as integers up to
        ``image_value_max`` at ``image_value_bits``, or IEEE floats of that width.
        """
        if kind is Kind.VOLUME:
            return ValueLayout(
                params.channels,
                ValueEncoding.UINT,
                max_value=params.volume_share_max,
                what="share max",
                parsed=params,
            )
        top = params.image_value_max
        enc = ValueEncoding.FLOAT if top is None else ValueEncoding.UINT
        return ValueLayout(
            params.channels,
            enc,
            bit_width=params.image_value_bits,
            max_value=top,
            what="" if top is None else "image max",
            parsed=params,
        )

    def wire_layout(self, kind: Kind, k: int, n: int, params: Mapping[str, object]) -> ValueLayout:
        """The layout for a header's k, n and parameter block (validated once, here)."""
        return self.layout(kind, self.params_type.from_wire(k, n, params))


def _to_rgb(v: np.ndarray) -> np.ndarray:
    """(H, W, C) floats in [0, 255] to uint8 RGB (one channel repeated)."""
    if v.shape[-1] == 1:
        v = np.repeat(v, 3, axis=-1)
    out: np.ndarray = np.clip(np.floor(v), 0, 255).astype(np.uint8)
    return out
