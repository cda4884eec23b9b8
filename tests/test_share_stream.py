"""Streamed owner path (issue 12): slab classification bit-identical to ``classify``,
brick-by-brick sparse shares identical to the whole-volume path under the test hook, the
same recovered images, lazy readers, and ``sharecast share`` in bounded memory with no
debris after a failure."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sharecast import schemes, wire
from sharecast.classify import RGBAVolume, classify, classify_slabs, opacity_u8
from sharecast.field._random import SeededRandomness, SystemRandomness
from sharecast.render import orbit
from sharecast.schemes import files as share_files
from sharecast.schemes.stream import (
    SecretSlab,
    attenuation_slabs,
    classified_slabs,
    mu_slabs,
    rgba_slabs,
    share_slabs,
)
from sharecast.schemes.xray import attenuation
from sharecast.volume import Volume, load_volume, shepp_logan_phantom
from sharecast.volume.bricks import BrickGrid

ROOT = Path(__file__).resolve().parents[1]


def _ct_like(shape=(45, 37, 52), seed=1) -> Volume:
    """A small int16 volume with air around a ball of 'tissue' and 'bone' (test data)."""
    nz, ny, nx = shape
    z, y, x = np.mgrid[0:nz, 0:ny, 0:nx]
    r = np.sqrt(((z - nz / 2) / nz) ** 2 + ((y - ny / 2) / ny) ** 2 + ((x - nx / 3) / nx) ** 2)
    rng = np.random.default_rng(seed)
    v = np.where(r < 0.3, 40, -1000) + np.where(r < 0.15, 900, 0) + rng.integers(-20, 20, shape)
    return Volume(v.astype(np.int16), spacing=(0.8, 0.9, 1.5))


@pytest.mark.parametrize(
    ("preset", "shading", "slab"),
    [("ct-bone", True, 7), ("ct-skin", False, 16), ("ct-muscle", True, 64)],
)
def test_slab_classification_bit_identical(preset: str, shading: bool, slab: int) -> None:
    vol = _ct_like()
    whole = classify(vol, preset, shading=shading)
    sc = classify_slabs(vol, preset, shading=shading, slab=slab)
    got = list(sc)
    assert [(s.z0, s.z1) for s in got] == sc.bounds()
    rgb = np.concatenate([s.rgb for s in got])
    alpha = np.concatenate([s.alpha for s in got])
    np.testing.assert_array_equal(rgb, whole.rgb)
    assert alpha.view(np.uint32).tolist() == whole.alpha.view(np.uint32).tolist()
    # the brick-row slabs the sharing consumes: classified 5 planes at a time
    rows = list(classified_slabs(sc, 16, sub_planes=5))
    np.testing.assert_array_equal(np.concatenate([r.secrets for r in rows]), whole.rgb)
    np.testing.assert_array_equal(
        np.concatenate([r.alpha_u8 for r in rows]), opacity_u8(whole.alpha)
    )
    assert sc.describe() == (whole.source, whole.meta)


def _quantised(rgba: RGBAVolume) -> RGBAVolume:
    """The volume as a datacenter sees it: opacity u8/255."""
    a = opacity_u8(rgba.alpha).astype(np.float32) / np.float32(255)
    return RGBAVolume(rgba.rgb, a, rgba.spacing, rgba.origin)


def _stream(tmp_path: Path, slabs, p, shape, *, b=16, seed=7, **kw):
    outs = [tmp_path / f"s{x}.bin" for x in range(1, p.n + 1)]
    res = share_slabs(
        slabs, p, shape=shape, outputs=outs, brick_size=b, randomness=SeededRandomness(seed), **kw
    )
    return res, outs


@pytest.mark.parametrize("scheme", ["mpvr", "msss", "rss"])
def test_sparse_shares_equal_whole_volume_path(scheme: str, tmp_path: Path) -> None:
    vol = _ct_like()
    rq = _quantised(classify(vol, "ct-bone"))
    p = schemes.default_params(scheme)
    whole = schemes.share_volume(rq, p, randomness=SeededRandomness(7))
    res, outs = _stream(
        tmp_path, rgba_slabs(rq, 16), p, rq.shape, spacing=rq.spacing, origin=rq.origin
    )
    grid = BrickGrid(rq.shape, 16)
    a8 = opacity_u8(rq.alpha)
    want_occ = grid.occupancy(a8)
    np.testing.assert_array_equal(res.occupancy, want_occ)
    assert 0 < res.present < grid.nbricks  # the test volume is really sparse
    assert res.nonzero_voxels == int(np.count_nonzero(a8))
    for x, path in enumerate(outs, start=1):
        with wire.open_share_volume(path) as r:
            assert r.header.sparse and r.header.x == x
            np.testing.assert_array_equal(r.occupancy, want_occ)
            bricks = list(r.iter_bricks())
        assert [b.index for b in bricks] == list(grid.present_indices(want_occ))
        for b in bricks:
            np.testing.assert_array_equal(
                b.values.astype(np.int64), whole[x - 1].values[b.slices].astype(np.int64)
            )
            np.testing.assert_array_equal(b.alpha, whole[x - 1].alpha[b.slices])
        # absent bricks carry no opacity at all (so nothing a renderer would see)
        for idx in grid.indices():
            if not want_occ[idx]:
                assert not a8[grid.slices(idx)].any()


def test_xray_streamed_never_sparse(tmp_path: Path) -> None:
    vol = _ct_like()
    p = schemes.default_params("xray")
    mu = attenuation(vol, d=p.d, mu_max=p.mu_max)
    whole = schemes.share_volume(mu, p, randomness=SeededRandomness(3))
    # the streamed μ equals the whole-volume mapping slab by slab
    slabs = list(attenuation_slabs(vol, p, brick_size=16))
    np.testing.assert_array_equal(np.concatenate([s.secrets[..., 0] for s in slabs]), mu.mu_fixed)
    res, outs = _stream(tmp_path, iter(slabs), p, vol.shape, seed=3)
    assert res.occupancy.all()
    for x, path in enumerate(outs, start=1):
        h = wire.peek_header(path.read_bytes())
        assert h.opacity is wire.Opacity.NONE and h.present == res.grid.nbricks
        sv = share_files.read_volume(path)
        np.testing.assert_array_equal(sv.values, whole[x - 1].values)
    np.testing.assert_array_equal(
        np.concatenate([s.secrets for s in mu_slabs(mu.mu_fixed, 16)])[..., 0], mu.mu_fixed
    )


@pytest.mark.parametrize("scheme", ["mpvr", "msss", "rss"])
def test_recovery_from_sparse_shares_equals_whole_volume(scheme: str, tmp_path: Path) -> None:
    """Render every share from the sparse files (absent bricks = 0) and from today's
    whole-volume shares of the same randomness: identical share images, identical
    recovered image; and, for fresh CSPRNG randomness, the same recovered image."""
    vol = shepp_logan_phantom(40)
    rq = _quantised(classify(vol, "colour-coded"))
    p = schemes.default_params(scheme)
    whole = schemes.share_volume(rq, p, randomness=SeededRandomness(11))
    _, outs = _stream(
        tmp_path, rgba_slabs(rq, 16), p, rq.shape, seed=11, spacing=rq.spacing, origin=rq.origin
    )
    sparse = [share_files.read_volume(o) for o in outs]
    assert wire.peek_header(outs[0].read_bytes()).present < BrickGrid(rq.shape, 16).nbricks
    cam = orbit(rq.shape, rq.spacing, rq.origin, azimuth=30, elevation=20, width=48, height=40)
    imgs_w = [schemes.render_share(s, cam) for s in whole]
    imgs_s = [schemes.render_share(s, cam) for s in sparse]
    for a, b in zip(imgs_w, imgs_s, strict=True):
        np.testing.assert_array_equal(a.values, b.values)
        np.testing.assert_array_equal(a.opacity, b.opacity)
    rec_w = schemes.recover(imgs_w)
    rec_s = schemes.recover(imgs_s)
    np.testing.assert_array_equal(rec_w.rgb, rec_s.rgb)
    assert rec_s.rgb.any()
    # production randomness (ChaCha20)
    outs2 = [tmp_path / f"c{x}.bin" for x in range(1, p.n + 1)]
    share_slabs(rgba_slabs(rq, 16), p, shape=rq.shape, outputs=outs2, brick_size=16,
                spacing=rq.spacing, origin=rq.origin)  # fmt: skip
    imgs_c = [schemes.render_share(share_files.read_volume(o), cam) for o in outs2]
    rec_c = schemes.recover(imgs_c).rgb.astype(int)
    if scheme == "mpvr":  # exact whatever the coefficients
        np.testing.assert_array_equal(rec_c, rec_w.rgb)
    else:  # real-valued schemes: the rounding depends on the coefficients (DESIGN §1)
        assert np.abs(rec_c - rec_w.rgb.astype(int)).max() <= 1


def test_brick_with_zero_opacity_is_not_written(tmp_path: Path) -> None:
    """A brick whose neighbourhood has no opacity never reaches a share file: its colour
    bytes are nowhere in the output."""
    shape = (32, 16, 48)
    rgb = np.full(shape + (3,), 200, dtype=np.uint8)
    a8 = np.zeros(shape, dtype=np.uint8)
    a8[2:10, 2:10, 2:10] = 255  # only near brick (0, 0, 0)
    slabs = [SecretSlab(z, z + 16, rgb[z : z + 16], a8[z : z + 16]) for z in (0, 16)]
    p = schemes.default_params("rss")
    res, outs = _stream(tmp_path, iter(slabs), p, shape)
    assert res.present == 1 and res.occupancy[0, 0, 0]
    for o in outs:
        h = wire.peek_header(o.read_bytes())
        assert h.total_size == o.stat().st_size
        assert h.payload_size == int(h.brick_record_sizes(np.array([0]))[0])


def test_share_slabs_refuses_misordered_slabs(tmp_path: Path) -> None:
    vol = _ct_like((20, 8, 8))
    rq = _quantised(classify(vol, "ct-bone"))
    p = schemes.default_params("mpvr")
    slabs = list(rgba_slabs(rq, 16))[::-1]
    with pytest.raises(schemes.ParameterError, match="brick rows in order"):
        _stream(tmp_path, iter(slabs), p, rq.shape)
    assert list(tmp_path.iterdir()) == []  # nothing left behind


def test_chacha_randomness_is_uniform_and_in_range() -> None:
    q = 2560000000013
    r = SystemRandomness()
    a = r.uniform(q, np.arange(200_000), 2)
    assert a.shape == (2, 200_000) and a.min() >= 0 and a.max() < q
    # the top bit of 42-bit values is set about (q − 2^41)/q of the time
    frac = float((a >= 2**41).mean())
    assert abs(frac - (q - 2**41) / q) < 0.01
    small = r.uniform(7, np.arange(70_000), 1)[0]
    counts = np.bincount(small, minlength=7)
    assert counts.min() > 9000 and counts.max() < 11000
    b = SystemRandomness().uniform(q, np.arange(1000), 1)
    assert not np.array_equal(a[0, :1000], b[0])  # a fresh key each time
    s1 = SeededRandomness(5).uniform(q, np.array([3, 9, 4]), 2)
    s2 = SeededRandomness(5).uniform(q, np.array([4, 3]), 2)
    assert s1[:, 0].tolist() == s2[:, 1].tolist() and s1[:, 2].tolist() == s2[:, 0].tolist()


@pytest.mark.parametrize("fmt", ["raw", "npy", "nii", "nrrd"])
def test_lazy_readers_memory_map(fmt: str, tmp_path: Path) -> None:
    import nibabel as nib
    import nrrd

    a = _ct_like((9, 10, 11)).data
    if fmt == "raw":
        path = tmp_path / "v_11x10x9_int16.raw"
        a.tofile(path)
    elif fmt == "npy":
        path = tmp_path / "v.npy"
        np.save(path, a)
    elif fmt == "nii":
        path = tmp_path / "v.nii"
        nib.save(nib.Nifti1Image(a.transpose(2, 1, 0), np.diag([1.0, 2.0, 3.0, 1.0])), path)
    else:
        path = tmp_path / "v.nrrd"
        nrrd.write(str(path), a, header={"encoding": "raw"}, index_order="C")
    lazy = load_volume(path, lazy=True)
    eager = load_volume(path)
    assert isinstance(lazy.data, np.memmap) and not lazy.data.flags.writeable
    assert not isinstance(eager.data, np.memmap)
    np.testing.assert_array_equal(np.asarray(lazy.data), a)
    assert lazy.spacing == eager.spacing and lazy.origin == eager.origin
    np.testing.assert_array_equal(classify(lazy, "ct-bone").rgb, classify(eager, "ct-bone").rgb)


def _write_raw(tmp_path: Path, shape: tuple[int, int, int]) -> Path:
    """A CT-like int16 raw file, written slab by slab (never whole in memory)."""
    nz, ny, nx = shape
    path = tmp_path / f"ct_{nx}x{ny}x{nz}_int16.raw"
    mm = np.memmap(path, dtype="<i2", mode="w+", shape=shape)
    y, x = np.mgrid[0:ny, 0:nx]
    for z in range(nz):
        r = np.hypot((y - ny / 2) / ny, (x - nx / 2) / nx) * (1 + 0.3 * np.sin(z / 20))
        mm[z] = np.where(r < 0.25, 60, -1000) + np.where(r < 0.1, 1000, 0)
    mm.flush()
    del mm
    return path


def _peak_rss_of(cmd: list[str], **kw) -> tuple[int, int, str]:
    """(exit status, peak RSS bytes: the child's own VmHWM, polled; output)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, **kw)
    peak = 0
    while p.poll() is None:
        try:
            for line in Path(f"/proc/{p.pid}/status").read_text().splitlines():
                if line.startswith("VmHWM:"):
                    peak = max(peak, int(line.split()[1]) * 1024)
        except OSError:
            pass
        time.sleep(0.02)
    out = p.stdout.read().decode() if p.stdout else ""
    return p.returncode, peak, out


def _share_cmd(vol: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "sharecast.cli", "share", str(vol), "-o", str(out), *extra]


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc (Linux)")
def test_share_command_streams_in_bounded_memory(tmp_path: Path) -> None:
    """512×512×48 int16 (12.6 M voxels): the whole-volume path needs ~170 bytes per voxel
    (> 2 GiB); the streamed command stays below 1.2 GiB including the mapped input."""
    shape = (48, 512, 512)
    vol = _write_raw(tmp_path, shape)
    out = tmp_path / "shares"
    cap = int(1.2 * 2**30)
    need_dense = 170 * int(np.prod(shape))
    assert need_dense > cap
    rc, peak, log = _peak_rss_of(_share_cmd(vol, out, "--workers", "2"))
    assert rc == 0, log
    assert 0 < peak < cap, f"peak RSS {peak / 2**30:.2f} GiB"
    heads = [wire.peek_header((out / f"share_{x}" / "share.bin").read_bytes()) for x in range(1, 6)]
    assert all(h.sparse and h.present < h.nbricks for h in heads)
    assert len({h.sharing_nonce for h in heads}) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == [vol.name, "shares"]


def _limit_file_size() -> None:  # pragma: no cover - runs in the child
    resource.setrlimit(resource.RLIMIT_FSIZE, (3 << 20, 3 << 20))


def test_share_command_disk_full_leaves_no_debris(tmp_path: Path) -> None:
    vol = _write_raw(tmp_path, (64, 96, 96))
    out = tmp_path / "out" / "shares"
    cmd = _share_cmd(vol, out)
    p = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=_limit_file_size)
    assert p.returncode == 2, p.stderr
    assert "disk full" in p.stderr and "nothing was written" in p.stderr
    assert "Traceback" not in p.stderr
    assert list((tmp_path / "out").iterdir()) == []
    # the same command without the limit works, and a second run replaces the first
    for _ in range(2):
        ok = subprocess.run(cmd, capture_output=True, text=True)
        assert ok.returncode == 0, ok.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["shares"]
    assert len(list(out.glob("share_*/share.bin"))) == 5


def test_share_command_dense_and_streamed_recover_the_same(tmp_path: Path) -> None:
    """``--dense`` (today's path, version-1 files) and the streamed default give share
    volumes that render and recover to the same image (up to the 8-bit opacity)."""
    from sharecast.cli import main

    vol = _write_raw(tmp_path, (40, 48, 56))
    for mode in ("dense", "streamed"):
        extra = ["--dense"] if mode == "dense" else []
        assert main(["share", str(vol), "-o", str(tmp_path / mode), "--scheme", "rss", *extra]) == 0
    d = [
        share_files.read_volume(tmp_path / "dense" / f"share_{x}" / "share.bin")
        for x in (1, 2, 3, 4)
    ]
    s = [
        share_files.read_volume(tmp_path / "streamed" / f"share_{x}" / "share.bin")
        for x in (1, 2, 3, 4)
    ]
    assert (
        wire.peek_header((tmp_path / "dense" / "share_1" / "share.bin").read_bytes()).version == 1
    )
    np.testing.assert_array_equal(opacity_u8(d[0].alpha), opacity_u8(s[0].alpha))
    cam = orbit(d[0].shape, d[0].spacing, d[0].origin, width=32, height=32)
    rd = schemes.recover([schemes.render_share(v, cam) for v in d]).rgb
    rs = schemes.recover([schemes.render_share(v, cam) for v in s]).rgb
    assert rs.any() and np.abs(rd.astype(int) - rs.astype(int)).max() <= 2
    assert os.path.getsize(tmp_path / "streamed" / "share_1" / "share.bin") < os.path.getsize(
        tmp_path / "dense" / "share_1" / "share.bin"
    )


@pytest.mark.parametrize(
    ("exc", "message"),
    [
        (KeyboardInterrupt(), "interrupted: nothing was written"),
        (MemoryError(), "out of memory while sharing"),
        (OSError(28, "No space left on device"), "disk full"),
    ],
)
def test_share_command_failures_are_clear_and_clean(
    exc: BaseException, message: str, tmp_path: Path, monkeypatch, capsys
) -> None:
    """Ctrl-C, MemoryError and a full disk half-way: exit 2, one clear line, no traceback,
    and nothing left (neither the output folder nor the temporary one)."""
    import sharecast.schemes.stream as stream
    from sharecast.cli import main

    real = stream.share_slabs

    def failing(slabs, params, *, outputs, **kw):
        it = iter(slabs)
        next(it)  # some work done, files being written
        for o in outputs:
            Path(o).write_bytes(b"partial")
        raise exc

    monkeypatch.setattr(stream, "share_slabs", failing)
    out = tmp_path / "o" / "shares"
    rc = main(["share", "--phantom-size", "40", "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and "Traceback" not in err
    assert list((tmp_path / "o").iterdir()) == []
    monkeypatch.setattr(stream, "share_slabs", real)
    assert main(["share", "--phantom-size", "40", "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["params.json"] + [
        f"share_{x}" for x in range(1, 6)
    ]
