"""A fourth scheme, defined here only: adding one touches schemes/ (its API) and a test.

``additive`` is (n, n) additive sharing over GF(q): shares s_1..s_{n−1} uniform on
[0, q) from the CSPRNG, s_n = C − Σ s_p mod q, so all n shares are needed and any n − 1
are uniform.  The datacenters ray-cast it with SR-MPVR's fixed-point arithmetic mod q (a
linear map), the client adds the n share images mod q and decodes ⌊C' / 10^(d+f)⌋.
Nothing outside this file knows it, yet it goes through the package-level dispatch, the
wire format (share volume and share image files) and the registry the CLI and the network
read their scheme choices from.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from sharecast import wire
from sharecast.classify import RGBAVolume
from sharecast.field import choose_q, mpvr_max_scaled_colour, uniform_below
from sharecast.render import Camera, Geometry, PreparedOpacity, orbit
from sharecast.render.shares import render_mod_q
from sharecast.schemes import (
    IncompatibleShares,
    InsufficientShares,
    ParameterError,
    Recovery,
    Scheme,
    SchemeParams,
    ShareImage,
    ShareVolume,
    default_params,
    get_scheme,
    recover,
    register,
    render_share,
    schemes,
    share_volume,
)
from sharecast.schemes import files as share_files
from sharecast.schemes._registry import unregister
from sharecast.schemes.preview import share_preview

D, F = 4, 6
Q = choose_q(D, F)


@dataclass(frozen=True)
class AdditiveParams(SchemeParams):
    """(n, n) additive sharing mod q, fixed-point rendering at d, f."""

    scheme = "additive"
    wire_required = ("q",)
    d: int = D
    f: int = F
    q: int = Q

    def _validate(self) -> None:
        if self.k != self.n:
            raise ParameterError(f"additive sharing needs every share: k = n, got {self.k}")
        if self.q <= mpvr_max_scaled_colour(self.d, self.f):
            raise ParameterError(f"q = {self.q} too small for d={self.d}, f={self.f}")

    @property
    def channels(self) -> int:
        return 3

    @property
    def tau(self) -> float:
        return 0.5 * 10.0 ** (-self.f)

    @property
    def volume_share_max(self) -> int:
        return self.q - 1

    @property
    def image_value_bits(self) -> int:
        return (self.q - 1).bit_length()

    @property
    def image_value_max(self) -> int:
        return self.q - 1

    def describe(self) -> str:
        return f"additive ({self.n}, {self.n}) mod {self.q}"


class Additive(Scheme[AdditiveParams]):
    name = "additive"
    display_name = "TEST-ADD"
    wire_code = 200
    params_type = AdditiveParams
    reveals = "nothing: any n − 1 shares are uniform on [0, q); the opacity is public"
    default_k = 3
    default_n = 3

    def volume_dtype(self, params: AdditiveParams) -> np.dtype[Any]:
        return np.dtype(np.int64)

    def share_volume(
        self,
        rgba: RGBAVolume,
        params: AdditiveParams,
        *,
        volume_id: str = "volume",
        progress: Callable[[float], None] | None = None,
    ) -> list[ShareVolume]:
        p = self.check(params)
        secret = rgba.rgb.astype(np.int64)
        parts = [uniform_below(secret.shape, p.q) for _ in range(p.n - 1)]
        last = secret.copy()
        for s in parts:
            last = (last - s) % p.q
        return [
            ShareVolume(p, x, v, rgba.alpha, rgba.spacing, rgba.origin, volume_id)
            for x, v in enumerate([*parts, last], start=1)
        ]

    def render_share(
        self,
        sv: ShareVolume,
        camera: Camera,
        *,
        step: float | None = None,
        prepared: PreparedOpacity | None = None,
        with_opacity: bool = True,
        view_id: str = "",
    ) -> ShareImage:
        p = self.check(sv.params)
        prep = prepared or PreparedOpacity.build(
            sv.alpha, Geometry(sv.shape, sv.spacing, sv.origin)
        )
        c, a = render_mod_q(sv.values, prep, camera, q=p.q, d=p.d, f=p.f, step=step, tau=p.tau)
        op = np.clip(np.floor(a * 255.0 + 0.5), 0, 255).astype(np.uint8) if with_opacity else None
        return ShareImage(p, sv.x, c, op, sv.volume_id, view_id)

    def recover(self, images: Sequence[ShareImage], *, verify: bool = True) -> Recovery:
        imgs = sorted(images, key=lambda im: im.x)
        p = self.check(imgs[0].params)
        if sorted(im.x for im in imgs) != list(range(1, p.n + 1)):
            raise InsufficientShares(f"additive sharing needs all {p.n} shares")
        if any(im.params != p for im in imgs):
            raise IncompatibleShares("share images of different sharings")
        total = np.zeros(imgs[0].values.shape, dtype=object)
        for im in imgs:
            total = (total + im.values.astype(object)) % p.q
        rgb = np.clip(total // 10 ** (p.d + p.f), 0, 255).astype(np.uint8)
        op = next(im.opacity for im in imgs if im.opacity is not None)
        return Recovery(rgb, op, tuple(im.x for im in imgs), message="all n shares used")


@pytest.fixture
def additive() -> Iterator[Additive]:
    scheme = register(Additive())
    try:
        yield scheme
    finally:
        unregister("additive")


def _volume() -> RGBAVolume:
    rng = np.random.default_rng(8)
    shape = (10, 9, 8)
    rgb = rng.integers(0, 256, shape + (3,), dtype=np.uint8)
    alpha = (rng.random(shape) ** 2 * 0.4).astype(np.float32)
    alpha[rng.random(shape) > 0.6] = 0
    return RGBAVolume(rgb, alpha, spacing=(1.0, 1.2, 0.9))


def _camera(rgba: RGBAVolume) -> Camera:
    g = Geometry.of(rgba)
    return orbit(g.shape, g.spacing, g.origin, azimuth=35.0, elevation=15.0, width=14, height=11)


def test_registered_scheme_is_found_everywhere(additive: Additive) -> None:
    assert get_scheme("additive") is additive
    assert [s.name for s in schemes()] == ["mpvr", "msss", "rss", "xray", "additive"]
    p = default_params("additive")
    assert isinstance(p, AdditiveParams) and (p.k, p.n) == (3, 3)
    assert SchemeParams.from_dict(p.to_dict()) == p  # the manifests' JSON form
    assert p.bits_per_pixel == 3 * 42 * 3 + 8 and p.overhead == pytest.approx(386 / 32 - 1)
    with pytest.raises(ParameterError, match="k = n"):
        additive.params(2, 3)
    with pytest.raises(ParameterError, match="k = 1 hands every datacenter the colour"):
        AdditiveParams(1, 1)
    with pytest.raises(ParameterError, match="already registered"):
        register(Additive())
    unregister("additive")
    with pytest.raises(ParameterError, match="unknown scheme 'additive'"):
        get_scheme("additive")
    register(additive)


def test_share_render_recover_through_the_package_dispatch(additive: Additive) -> None:
    rgba = _volume()
    cam = _camera(rgba)
    p = additive.params(3, 3)
    shares = share_volume(rgba, p, volume_id="add-1")
    assert [sv.x for sv in shares] == [1, 2, 3] and all(sv.params is p for sv in shares)
    images = [render_share(sv, cam, view_id="v1") for sv in shares]
    got = recover(images)
    # the same linear fixed-point arithmetic mod q as SR-MPVR: a (2, 2) SR-MPVR sharing of
    # the same volume at the same d, f, q recovers exactly the same image
    mp = default_params("mpvr", 2, 2, d=D, f=F, q=Q)
    want = recover([render_share(sv, cam) for sv in share_volume(rgba, mp)])
    assert np.array_equal(got.rgb, want.rgb) and np.array_equal(got.opacity, want.opacity)
    assert got.rgb.any()  # the view hits the volume
    with pytest.raises(InsufficientShares, match="all 3"):
        recover(images[:2])
    assert share_preview(images[0]).shape == (11, 14, 3)


def test_wire_round_trip_of_share_volume_and_share_image(additive: Additive, tmp_path) -> None:
    rgba = _volume()
    cam = _camera(rgba)
    p = additive.params(3, 3)
    shares = share_volume(rgba, p, volume_id="add-1")
    buf = share_files.encode_volume(shares[1])
    assert buf[9] == 200  # the scheme byte of the header
    h = wire.peek_header(buf)
    assert (h.scheme, h.x, h.k, h.n, h.bit_width) == ("additive", 2, 3, 3, 42)
    back = share_files.decode_volume(buf)
    assert back.params == p and back.x == 2 and back.volume_id == "add-1"
    assert back.values.dtype == np.int64 and np.array_equal(back.values, shares[1].values)
    assert back.alpha.tobytes() == shares[1].alpha.tobytes()
    paths = [share_files.write_volume(tmp_path / f"s{sv.x}.shc", sv) for sv in shares]
    images = [render_share(share_files.read_volume(path), cam) for path in paths]
    decoded = []
    for im in images:
        data = share_files.encode_image(im, with_opacity=im.x == 1)
        assert len(data) == share_files.image_size(
            p, 14, 11, x=im.x, volume_id="add-1", with_opacity=im.x == 1
        )
        decoded.append(share_files.decode_image(data))
    for a, b in zip(images, decoded, strict=True):
        assert b.params == p and np.array_equal(a.values, b.values)
    assert decoded[1].opacity is None and np.array_equal(decoded[0].opacity, images[0].opacity)
    assert np.array_equal(recover(decoded).rgb, recover(images).rgb)


def test_wire_refuses_what_the_scheme_refuses(additive: Additive) -> None:
    rgba = _volume()
    sv = share_volume(rgba, additive.params(2, 2))[0]
    buf = bytearray(share_files.encode_volume(sv))
    good = share_files.decode_volume(bytes(buf))
    assert good.params.k == 2
    # k = 1 in the header (CRC recomputed): the parameter class refuses it, as a wire error
    struct.pack_into("<H", buf, 12, 1)
    hsize = wire.peek_header(share_files.encode_volume(sv)).header_size
    struct.pack_into("<I", buf, 44, zlib.crc32(bytes(buf[:44]) + bytes(buf[48:hsize])))
    with pytest.raises(wire.BadParameter, match="additive parameters: need 2 <= k"):
        wire.peek_header(bytes(buf))
    values = sv.values.copy()
    values[0, 0, 0, 0] = Q  # outside [0, q): the scheme's layout bounds the values
    with pytest.raises(wire.BadParameter, match="share max"):
        wire.encode_share_volume(
            values, sv.alpha, scheme="additive", x=1, k=2, n=2, volume_id="v", params={"q": Q}
        )
    with pytest.raises(wire.BadParameter, match="needs parameter 'q'"):
        wire.encode_share_volume(
            sv.values, sv.alpha, scheme="additive", x=1, k=2, n=2, volume_id="v"
        )
