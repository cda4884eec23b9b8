"""Bits and bytes a client receives per frame, and the data overhead (paper 7.2.2).

Conventional server-side rendering sends one RGBA8 pixel: 32 bits. A secure client
receives k share images; in the paper's accounting (3 colour channels for SR-MPVR and
SR-MSSS, one for SR-RSS, opacity 8 bits once)

    bits per pixel = 3·b·k + 8   (SR-MPVR: b = ⌈log2 q⌉; SR-MSSS: b = float bits)
                   = 4·b + 8     (SR-RSS (3, 4, 5): b = bit length of 65535·10^g),

and the overhead, "times more than conventional", is (bits − 32) / 32 = bits/32 − 1:
(3·42·3 − 24)/32 ≈ 11 for SR-MPVR, (3·32·3 − 24)/32 ≈ 8 for SR-MSSS, (4·20 + 8 − 32)/32 ≈ 2
for SR-RSS at g = 1 (the paper's figures).

Here the bytes are **measured**: every share image is encoded with
:func:`sharecast.schemes.files.encode_image` (the wire format sent over the network), the
opacity in the first image only (``opacity="once"``) or in every image (``"all"``, what a
verifying client asks for to compare them). Bits per pixel are 8·bytes / (W·H), so they
include the headers and digests; :attr:`FrameBytes.extra_bytes` is what the encoding adds
beyond the formula.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from ..schemes import ShareImage
from ..schemes.files import encode_image

#: Bits per pixel of conventional server-side rendering (RGBA, 8 bits each).
CONVENTIONAL_BITS = 32


def formula_bits(channels: int, b: int, k: int, opacity_bits: int = 8) -> int:
    """channels·b·k + opacity bits: 3bk + 8 (SR-MPVR, SR-MSSS), 4b + 8 (SR-RSS, 1 channel)."""
    if channels < 1 or b < 1 or k < 1:
        raise ValueError(f"need channels, b, k >= 1, got {channels}, {b}, {k}")
    return channels * b * k + opacity_bits


def overhead(bits_per_pixel: float) -> float:
    """The paper's data overhead: (bits − 32) / 32 times more than conventional."""
    return bits_per_pixel / CONVENTIONAL_BITS - 1.0


@dataclass(frozen=True)
class FrameBytes:
    """Measured wire bytes of the share images one frame needs."""

    scheme: str
    k: int
    images: int
    width: int
    height: int
    image_bytes: tuple[int, ...]
    opacity_images: int  # how many of the images carry the opacity
    b: int  # bits per share value on the wire
    channels: int

    @property
    def total_bytes(self) -> int:
        return int(sum(self.image_bytes))

    @property
    def pixels(self) -> int:
        return self.width * self.height

    @property
    def bits_per_pixel(self) -> float:
        """8·bytes / pixels, headers included."""
        return 8.0 * self.total_bytes / self.pixels

    @property
    def overhead(self) -> float:
        """(bits per pixel − 32) / 32 from the measured bytes."""
        return overhead(self.bits_per_pixel)

    @property
    def formula_bits(self) -> int:
        """channels·b·images + 8·opacity images: the paper's count for these images."""
        return self.channels * self.b * self.images + 8 * self.opacity_images

    @property
    def extra_bytes(self) -> float:
        """Bytes beyond the formula: headers, parameter blocks, digests, padding."""
        return self.total_bytes - self.formula_bits * self.pixels / 8.0

    def to_dict(self) -> dict[str, object]:
        return {
            "scheme": self.scheme,
            "k": self.k,
            "images": self.images,
            "width": self.width,
            "height": self.height,
            "image_bytes": list(self.image_bytes),
            "total_bytes": self.total_bytes,
            "opacity_images": self.opacity_images,
            "b": self.b,
            "bits_per_pixel": self.bits_per_pixel,
            "overhead": self.overhead,
            "formula_bits": self.formula_bits,
            "extra_bytes": self.extra_bytes,
        }


def measure_frame(
    images: Sequence[ShareImage], *, opacity: Literal["once", "all"] = "once"
) -> FrameBytes:
    """Encode ``images`` as a client receives them and count the bytes."""
    imgs = list(images)
    if not imgs:
        raise ValueError("no share images to measure")
    p = imgs[0].params
    sizes = []
    for i, im in enumerate(imgs):
        with_op = opacity == "all" or i == 0
        if with_op and im.opacity is None:
            raise ValueError(f"share image {im.x} carries no opacity")
        sizes.append(len(encode_image(im, with_opacity=with_op)))
    w, h = imgs[0].size
    n_op = len(imgs) if opacity == "all" else 1
    return FrameBytes(
        p.scheme, p.k, len(imgs), w, h, tuple(sizes), n_op, p.image_value_bits, p.channels
    )
