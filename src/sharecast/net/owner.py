"""The owner: pre-classify, share, upload share p to datacenter p, write the client manifest.

::

    from sharecast.net import publish
    res = publish(volume, ["dc1=https://dc1:8700", ...], key="owner.key", ca="ca.pem",
                  scheme="mpvr", k=3, preset="ct-bone", label="head CT",
                  manifest_path="head.manifest.json")
    res.manifest                      # signed; what a client needs (no secrets)

Nothing but share volumes leaves the owner: the plaintext colours, the polynomial
coefficients, the RGBA volume and the human ``label`` stay in this process (the label only
in the signed manifest). The volume id is random (128 bits), never derived from a file name,
and every sharing gets a random sharing nonce. Uploads run concurrently (one connection per
datacenter), each body streamed from its wire encoding and signed (:mod:`.auth`) for that
one datacenter with the body's ``Content-Digest: sha-256`` (which the datacenter checks
before accepting it); the encodings are made one share at a time, so at most one int64 share
volume beyond those not yet encoded is alive (``release=True`` drops each share once it is
encoded). The manifest lists each upload's SHA-256 and is signed by the owner's key.
"""

from __future__ import annotations

import asyncio
import dataclasses
import hashlib
import json
import os
import re
import secrets
import shutil
import time
from collections.abc import AsyncIterator, Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any
from urllib.parse import quote

import httpx

from ..classify import RGBAVolume, classify
from ..schemes import SchemeParams, ShareVolume, default_params, share_volume
from ..schemes.files import encode_volume
from ..schemes.xray import MuVolume
from ..volume import Volume, load_volume
from .auth import EMPTY_SHA256, OWNER_KEY_ENV, Signer, check_datacenter_id
from .client import KeyArg, resolve_private_key
from .errors import ConfigError, UploadError
from .manifest import DatacenterEntry, Manifest, check_url
from .store import check_volume_id
from .transport import check_transport, ssl_context
from .wireio import MEDIA_TYPE

SLICE = 1 << 20  # bytes per streamed body piece (and progress step)

Progress = Callable[[str, float, float], None]  # (task, completed, total)


@dataclass(frozen=True)
class UploadResult:
    """One datacenter's acceptance of its share volume."""

    url: str
    datacenter: str
    x: int
    nbytes: int
    seconds: float
    sha256: str
    sharing_nonce: str
    stored: dict[str, Any]


@dataclass(frozen=True)
class PublishResult:
    manifest: Manifest
    manifest_path: Path | None
    uploads: tuple[UploadResult, ...]
    timings: dict[str, float]


Endpoint = str | tuple[str, str]


def new_volume_id() -> str:
    """A random volume id: 128 bits from the CSPRNG, 32 hex digits (no patient data)."""
    return secrets.token_hex(16)


def parse_endpoint(item: Endpoint) -> tuple[str, str]:
    """``(datacenter id, base URL)`` from ``"ID=URL"`` or an ``(id, url)`` pair."""
    if isinstance(item, tuple):
        dc, url = item
    else:
        dc, sep, url = str(item).partition("=")
        if not sep or "://" in dc:
            raise ConfigError(
                f"datacenter must be given as ID=URL (e.g. dc1=https://host:8700), got {item!r}"
            )
    return check_datacenter_id(dc), check_url(url)


def prepare(
    volume: Volume | RGBAVolume | MuVolume | str | Path,
    *,
    preset: str | None = None,
    shading: bool = True,
    progress: Callable[[float], None] | None = None,
) -> RGBAVolume | MuVolume:
    """The pre-classified volume: an RGBAVolume (or the xray scheme's MuVolume) as is; a
    Volume or file classified."""
    if isinstance(volume, RGBAVolume | MuVolume):
        return volume
    if isinstance(volume, str | Path):
        volume = load_volume(volume)
    if not isinstance(volume, Volume):
        raise ConfigError(
            f"cannot publish a {type(volume).__name__}: give a Volume, an "
            "RGBAVolume or a volume file"
        )
    preset = preset or ("colour-coded" if "lesion_range" in volume.meta else "ct-bone")
    return classify(volume, preset, shading=shading, progress=progress)


@dataclass(frozen=True)
class SpooledShare:
    """One share volume's wire encoding on the owner's disk (what is uploaded, and what a
    resumed upload continues)."""

    x: int
    path: Path
    sha256: str
    nbytes: int


def spool_share(sv: ShareVolume, path: Path) -> SpooledShare:
    """Write ``sv``'s wire encoding to ``path`` (fsynced), with its SHA-256."""
    data = encode_volume(sv)
    digest = hashlib.sha256(data).hexdigest()
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return SpooledShare(int(sv.x), path, digest, len(data))


def _file_part_sha256(path: Path, offset: int) -> bytes:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        f.seek(offset)
        while block := f.read(SLICE * 4):
            h.update(block)
    return h.digest()


def _detail(r: httpx.Response) -> str:
    try:
        return str(r.json()["detail"])
    except (ValueError, KeyError, TypeError):
        return r.text[:200]


class _Refusal(UploadError):
    """A datacenter refused the upload for good (a 4xx other than 409 on a resume offset):
    retrying the same bytes cannot succeed."""


async def _signed(
    http: httpx.AsyncClient, method: str, url: str, signer: Signer, dc: str
) -> httpx.Response:
    return await http.request(method, url, headers=signer.headers(method, url, dc, EMPTY_SHA256))


async def _upload_spooled(
    http: httpx.AsyncClient,
    endpoint: tuple[str, str],
    signer: Signer,
    share: SpooledShare,
    volume_id: str,
    *,
    replace: bool,
    sharing_nonce: str,
    progress: Progress | None,
) -> UploadResult:
    """Upload one spooled share, resuming where the datacenter says it got (it keeps an
    interrupted upload's bytes under its ``tmp/``, keyed by volume id and upload digest);
    nothing is sent again for a share it already stores with that digest."""
    dc, url = endpoint
    vid = quote(volume_id)
    task = f"share {share.x} -> {url}"
    state_url = f"{url}/v1/uploads/{vid}?upload_sha256={share.sha256}"
    r = await _signed(http, "GET", state_url, signer, dc)
    offset = 0
    if r.status_code == 200:
        state = r.json()
        if state.get("stored"):
            r = await _signed(http, "GET", f"{url}/v1/volumes/{vid}", signer, dc)
            if r.status_code == 200 and r.json().get("upload_sha256") == share.sha256:
                if progress:
                    progress(task, share.nbytes, share.nbytes)
                return UploadResult(
                    url, dc, share.x, share.nbytes, 0.0, share.sha256, sharing_nonce, r.json()
                )
        offset = int(state.get("received", 0))
        if not 0 <= offset < share.nbytes:
            offset = 0
    elif r.status_code != 404:  # an older datacenter without resumable uploads: start over
        raise UploadError(f"HTTP {r.status_code}: {_detail(r)}")
    digest = await asyncio.to_thread(_file_part_sha256, share.path, offset)
    total = share.nbytes

    async def body() -> AsyncIterator[bytes]:
        with open(share.path, "rb") as f:
            f.seek(offset)
            done = offset
            while chunk := await asyncio.to_thread(f.read, SLICE):
                yield chunk
                done += len(chunk)
                if progress:
                    progress(task, done, total)

    target = (
        f"{url}/v1/volumes/{vid}?replace={str(replace).lower()}"
        f"&sharing_nonce={sharing_nonce}&upload_sha256={share.sha256}&offset={offset}"
    )
    headers = {
        **signer.headers("PUT", target, dc, digest),
        "Content-Type": MEDIA_TYPE,
        "Content-Length": str(total - offset),
    }
    if progress:
        progress(task, offset, total)
    t0 = time.perf_counter()
    r = await http.put(target, content=body(), headers=headers)
    if r.status_code != 201:
        err = f"HTTP {r.status_code}: {_detail(r)}"
        if 400 <= r.status_code < 500 and r.status_code not in (408, 409, 429):
            raise _Refusal(err)
        raise UploadError(err)
    stored = r.json()
    if stored.get("upload_sha256") != share.sha256:
        raise UploadError(f"{url} stored a different digest than the one uploaded")
    return UploadResult(
        url, dc, share.x, total, time.perf_counter() - t0, share.sha256, sharing_nonce, stored
    )


async def aupload_spooled(
    shares: Sequence[SpooledShare],
    datacenters: Sequence[Endpoint],
    key: KeyArg,
    volume_id: str,
    *,
    sharing_nonce: str,
    replace: bool = False,
    ca: str | os.PathLike[str] | None = None,
    insecure_http: bool = False,
    timeout: float = 600.0,
    transport: httpx.AsyncBaseTransport | None = None,
    progress: Progress | None = None,
) -> list[UploadResult]:
    """Upload spooled share ``p`` to datacenter ``p`` concurrently (each request signed for
    that datacenter), resuming interrupted ones; :class:`UploadError` (``failures``) if any
    fails, with ``refused`` True when some datacenter refused for good."""
    eps = [parse_endpoint(d) for d in datacenters]
    for _dc, u in eps:
        check_transport(u, insecure_http=insecure_http)
    if len(eps) != len(shares):
        raise ConfigError(f"{len(shares)} share volumes for {len(eps)} datacenters")
    signer = Signer(resolve_private_key(key, OWNER_KEY_ENV, "owner", "--key"))
    async with httpx.AsyncClient(
        timeout=httpx.Timeout(timeout, connect=10.0), transport=transport, verify=ssl_context(ca)
    ) as http:
        results = await asyncio.gather(
            *(
                _upload_spooled(
                    http,
                    ep,
                    signer,
                    sh,
                    volume_id,
                    replace=replace,
                    sharing_nonce=sharing_nonce,
                    progress=progress,
                )
                for sh, ep in zip(shares, eps, strict=True)
            ),
            return_exceptions=True,
        )
    failures: dict[str, str] = {}
    refused = False
    for (_dc, u), res in zip(eps, results, strict=True):
        if isinstance(res, BaseException):
            if isinstance(res, MemoryError):
                failures[u] = "out of memory on the owner's machine"
                continue
            if not isinstance(res, UploadError | httpx.HTTPError | OSError):
                raise res
            refused = refused or isinstance(res, _Refusal)
            failures[u] = str(res) or type(res).__name__
    if failures:
        lines = "; ".join(f"{u}: {m}" for u, m in failures.items())
        raise UploadError(
            f"upload failed at {len(failures)} of {len(eps)} datacenter(s): {lines}",
            failures=failures,
            refused=refused,
        )
    return list(results)  # type: ignore[arg-type]


async def arollback(
    volume_id: str,
    datacenters: Sequence[Endpoint],
    key: KeyArg,
    digests: Sequence[str],
    *,
    ca: str | os.PathLike[str] | None = None,
    insecure_http: bool = False,
    timeout: float = 60.0,
    transport: httpx.AsyncBaseTransport | None = None,
) -> dict[str, str]:
    """Undo a publish on every datacenter: delete the volume where it is stored with this
    publish's digest (never another upload of the same id) and drop kept partial uploads.
    Returns ``{url: what happened}``; unreachable datacenters are reported, not raised."""
    eps = [parse_endpoint(d) for d in datacenters]
    signer = Signer(resolve_private_key(key, OWNER_KEY_ENV, "owner", "--key"))
    vid = quote(volume_id)
    out: dict[str, str] = {}

    async def one(http: httpx.AsyncClient, ep: tuple[str, str], digest: str) -> None:
        dc, url = ep
        try:
            await _signed(http, "DELETE", f"{url}/v1/uploads/{vid}", signer, dc)
            r = await _signed(http, "GET", f"{url}/v1/volumes/{vid}", signer, dc)
            if r.status_code == 200 and r.json().get("upload_sha256") == digest:
                d = await _signed(http, "DELETE", f"{url}/v1/volumes/{vid}", signer, dc)
                out[url] = "deleted" if d.status_code == 200 else f"HTTP {d.status_code}"
            else:
                out[url] = "nothing stored"
        except httpx.HTTPError as exc:
            out[url] = f"unreachable ({type(exc).__name__}): roll back later with --rollback"

    async with httpx.AsyncClient(
        timeout=httpx.Timeout(timeout, connect=10.0), transport=transport, verify=ssl_context(ca)
    ) as http:
        await asyncio.gather(*(one(http, ep, d) for ep, d in zip(eps, digests, strict=True)))
    return out


def manifest_for(
    share: ShareVolume | RGBAVolume | MuVolume | _Geometry,
    params: SchemeParams,
    volume_id: str,
    uploads: Sequence[UploadResult],
    key: KeyArg = None,
    *,
    label: str | None = None,
    direction: Any = None,
) -> Manifest:
    """The owner-signed manifest of a volume whose shares ``uploads`` went out.

    ``share``: any share volume of it (or the RGBA volume) for the geometry; ``direction``
    the volume's patient orientation ``D`` (``Volume.direction``; public geometry).
    """
    if not uploads:
        raise ConfigError("no uploads to describe")
    nonces = {u.sharing_nonce for u in uploads}
    if len(nonces) != 1:
        raise ConfigError("the uploads belong to different sharings")
    shape = share.shape
    m = Manifest(
        volume_id,
        params,
        tuple(DatacenterEntry(u.url, u.x, u.datacenter, u.sha256) for u in uploads),
        (int(shape[0]), int(shape[1]), int(shape[2])),
        (float(share.spacing[0]), float(share.spacing[1]), float(share.spacing[2])),
        (float(share.origin[0]), float(share.origin[1]), float(share.origin[2])),
        sharing_nonce=nonces.pop(),
        label=label,
        direction=direction,
    )
    return m.sign(resolve_private_key(key, OWNER_KEY_ENV, "owner", "--key"))


async def aupload(
    shares: Sequence[ShareVolume | None],
    datacenters: Sequence[Endpoint],
    key: KeyArg = None,
    *,
    replace: bool = False,
    release: bool = False,
    sharing_nonce: str | None = None,
    ca: str | os.PathLike[str] | None = None,
    insecure_http: bool = False,
    timeout: float = 600.0,
    transport: httpx.AsyncBaseTransport | None = None,
    progress: Progress | None = None,
    spool: str | os.PathLike[str] | None = None,
) -> list[UploadResult]:
    """Upload ``shares[p]`` to datacenter ``p`` concurrently, each request signed by the
    owner's ``key`` for that datacenter's id; raise :class:`UploadError` if any fails.

    Each share is first encoded to a file in ``spool`` (default: a temporary folder,
    removed afterwards), one at a time (``release=True`` replaces each entry of
    ``shares`` by None once it is written), and streamed from there.
    ``sharing_nonce``: 32 hex digits stored with every share and written into its header
    (default: the one the share volumes carry from :func:`share_volume`, else fresh)."""
    import tempfile

    eps = [parse_endpoint(d) for d in datacenters]
    if len(eps) != len(shares):
        raise ConfigError(f"{len(shares)} share volumes for {len(eps)} datacenters")
    carried = {sv.sharing_nonce for sv in shares if sv is not None and sv.sharing_nonce}
    if len(carried) > 1 or (sharing_nonce and carried and carried != {sharing_nonce}):
        raise ConfigError(
            "the share volumes belong to different sharings (their sharing nonces differ"
            + (" from the one given)" if sharing_nonce else ")")
        )
    nonce = sharing_nonce or (carried.pop() if carried else secrets.token_hex(16))
    work: list[ShareVolume | None] = (
        shares if (release and isinstance(shares, list)) else list(shares)
    )
    vids = {sv.volume_id for sv in work if sv is not None}
    if len(vids) != 1:
        raise ConfigError("the share volumes must belong to one volume id")
    vid = vids.pop()
    with tempfile.TemporaryDirectory(dir=spool) as d:
        spooled = []
        for i, sv in enumerate(work):
            assert sv is not None
            sv = dataclasses.replace(sv, sharing_nonce=nonce)
            spooled.append(await asyncio.to_thread(spool_share, sv, Path(d) / f"share_{sv.x}.shc"))
            work[i] = None
            del sv
        return await aupload_spooled(
            spooled, eps, key, vid, sharing_nonce=nonce, replace=replace, ca=ca,
            insecure_http=insecure_http, timeout=timeout, transport=transport, progress=progress,
        )  # fmt: skip


def upload_shares(
    shares: Sequence[ShareVolume], datacenters: Sequence[Endpoint], key: KeyArg = None, **kw: Any
) -> list[UploadResult]:
    """Synchronous :func:`aupload`."""
    return asyncio.run(aupload(shares, datacenters, key, **kw))


class _RichProgress:
    """Rich progress bars: classify, share, then one bar per upload (bytes, speed)."""

    def __init__(self) -> None:
        from rich.progress import (
            BarColumn,
            DownloadColumn,
            Progress,
            TaskProgressColumn,
            TextColumn,
            TimeElapsedColumn,
            TransferSpeedColumn,
        )
        from rich.text import Text

        def bytes_only(column: Any) -> Any:
            class Col(column):  # type: ignore[misc]
                def render(self, task: Any) -> Any:
                    return super().render(task) if task.fields.get("bytes") else Text("")

            return Col()

        self.p = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            TaskProgressColumn(),
            bytes_only(DownloadColumn),
            bytes_only(TransferSpeedColumn),
            TimeElapsedColumn(),
        )
        self.tasks: dict[str, Any] = {}

    def __call__(self, name: str, done: float, total: float, *, nbytes: bool = True) -> None:
        if name not in self.tasks:
            self.tasks[name] = self.p.add_task(name, total=total, bytes=nbytes)
        self.p.update(self.tasks[name], completed=done, total=total)

    def fraction(self, name: str) -> Callable[[float], None]:
        return lambda f: self(name, f, 1.0, nbytes=False)


def publish(
    volume: Volume | RGBAVolume | MuVolume | str | Path,
    datacenters: Sequence[Endpoint],
    *,
    key: KeyArg = None,
    scheme: str = "mpvr",
    k: int | None = None,
    n: int | None = None,
    params: SchemeParams | dict[str, int] | None = None,
    preset: str | None = None,
    shading: bool = True,
    volume_id: str | None = None,
    label: str | None = None,
    manifest_path: str | Path | None = None,
    replace: bool = False,
    ca: str | os.PathLike[str] | None = None,
    insecure_http: bool = False,
    progress: bool | Progress = True,
    timeout: float = 600.0,
    transport: httpx.AsyncBaseTransport | None = None,
    spool: str | Path | None = None,
    sparse: bool | None = None,
) -> PublishResult:
    """Pre-classify, share and upload a volume; return (and optionally write) its signed manifest.

    The share files are written to a publish folder first (``spool``, default
    :func:`default_spool`) with ``publish.json``, then streamed to the datacenters with
    progress; the folder is removed once every datacenter stored its share. An interrupted
    publish keeps the folder (and each datacenter the bytes it received):
    :func:`resume` finishes it, :func:`rollback` undoes it on every datacenter. When a
    datacenter refuses for good (e.g. 413, 422) the publish is rolled back at once.

    ``sparse``: True shares brick by brick into sparse share files (only bricks with
    opacity within one voxel, opacity rounded to 8 bits: what the datacenters then
    render), in bounded memory; None (default) does so when the opacity already is
    8-bit, else uploads today's dense format (exact float32 opacity); False: dense.

    Args:
        volume: a :class:`Volume` (classified with ``preset``), an :class:`RGBAVolume`, or
            a volume file.
        datacenters: ``"ID=URL"`` strings or ``(id, url)`` pairs; datacenter p (1-based)
            receives share p.
        key: the owner's private key (a :class:`PrivateKey` or a file; default the file
            ``$SHARECAST_OWNER_KEY`` names): signs every upload and the manifest.
        scheme, k, n: the sharing (n defaults to the number of datacenters; defaults as
            :func:`sharecast.schemes.default_params`); ``params`` gives the full
            :class:`SchemeParams` (or its extra keywords: ``{"d": 4, "f": 6}``) instead.
        volume_id: the id on the datacenters (default: random, 128 bits).
        label: a human name kept in the signed manifest only (never sent to a datacenter).
        manifest_path: write the manifest there.
        ca, insecure_http: transport (:mod:`.transport`).
        progress: rich progress bars on the terminal (True), none (False), or a callable
            ``(task, done, total)`` told each upload's bytes.
        transport: an httpx transport (tests record what is sent).

    Raises:
        UploadError: some datacenter refused or could not be reached (``resume`` names the
            folder to resume from, or ``rolled_back`` what the rollback did).
    """
    eps = [parse_endpoint(d) for d in datacenters]
    if not eps:
        raise ConfigError("give at least one datacenter (ID=URL)")
    for _dc, u in eps:
        check_transport(u, insecure_http=insecure_http)
    owner = resolve_private_key(key, OWNER_KEY_ENV, "owner", "--key")
    if isinstance(params, SchemeParams):
        p = params
    else:
        p = default_params(scheme, k, n if n is not None else len(eps), **(params or {}))
    if p.n != len(eps):
        raise ConfigError(
            f"n = {p.n} shares but {len(eps)} datacenters: give one datacenter per share"
        )
    vid = check_volume_id(volume_id or new_volume_id())
    folder = Path(spool) if spool is not None else default_spool(vid, manifest_path)
    if (folder / STATE).exists():
        raise ConfigError(
            f"{folder} holds an unfinished publish: finish it with `sharecast publish "
            f"--resume {folder}` or undo it with `--rollback {folder}`"
        )
    bars = _RichProgress() if progress is True else None
    upload_progress: Progress | None = bars if bars else (progress or None)  # type: ignore[assignment]
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    ctx = bars.p if bars else _Null()
    if isinstance(volume, str | Path):
        volume = load_volume(volume)
    direction = volume.direction if isinstance(volume, Volume) else None
    with ctx:
        rgba = prepare(
            volume,
            preset=preset,
            shading=shading,
            progress=bars.fraction("classify") if bars else None,
        )
        timings["classify_s"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)  # the owner's shares
        try:
            spooled, nonce = _share_into(
                rgba, p, vid, folder,
                bars.fraction(f"share ({p.describe()})") if bars else None, sparse,
            )  # fmt: skip
        except MemoryError:
            shutil.rmtree(folder, ignore_errors=True)
            raise ConfigError(
                "the owner's machine ran out of memory while sharing; nothing was sent"
            ) from None
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise
        timings["share_s"] = time.perf_counter() - t1
        state = PublishState(
            vid, nonce, p, tuple(eps), tuple(spooled), label, replace,
            (int(rgba.shape[0]), int(rgba.shape[1]), int(rgba.shape[2])),
            tuple(float(v) for v in rgba.spacing), tuple(float(v) for v in rgba.origin),
            None if manifest_path is None else str(manifest_path), False, direction,
        )  # fmt: skip
        state.save(folder)
        return _finish(
            state, folder, owner, timings, ca=ca, insecure_http=insecure_http,
            timeout=timeout, transport=transport, bars=upload_progress,
        )  # fmt: skip


def _share_into(
    rgba: RGBAVolume | MuVolume,
    p: SchemeParams,
    volume_id: str,
    folder: Path,
    progress: Callable[[float], None] | None,
    sparse: bool | None,
) -> tuple[list[SpooledShare], str]:
    """Write the n share files ``folder/share_<x>.shc``; returns them (with their
    SHA-256) and the sharing nonce.

    Sparse (``sparse=True``, or ``None`` when the opacity already is 8-bit: every A a
    float32 k/255): brick by brick (:func:`sharecast.schemes.stream.share_slabs`), only
    the present bricks, opacity as 8 bits, in bounded memory — a brick with zero opacity
    (and none within one voxel) is never shared or sent. Dense (``sparse=None`` with
    other opacity, or False): today's whole-volume format with exact float32 opacity (the
    datacenter still stores only the present bricks)."""
    from ..render.bricks import exact_u8
    from ..schemes.stream import mu_slabs, rgba_slabs, share_slabs

    if isinstance(rgba, RGBAVolume) and sparse is None:
        sparse = exact_u8(rgba.alpha) is not None
    if isinstance(rgba, RGBAVolume) and not sparse:
        out = []
        nonce = secrets.token_hex(16)
        shares: list[ShareVolume | None] = list(
            share_volume(rgba, p, volume_id=volume_id, progress=progress)
        )
        for i, sv in enumerate(shares):
            assert sv is not None
            sv = dataclasses.replace(sv, sharing_nonce=nonce)
            out.append(spool_share(sv, folder / f"share_{sv.x}.shc"))
            shares[i] = None
            del sv
        return out, nonce
    slabs = rgba_slabs(rgba) if isinstance(rgba, RGBAVolume) else mu_slabs(rgba.mu_fixed)
    paths = [folder / f"share_{x}.shc" for x in range(1, p.n + 1)]
    res = share_slabs(
        slabs, p, shape=rgba.shape, outputs=paths, volume_id=volume_id,
        spacing=tuple(float(v) for v in rgba.spacing),  # type: ignore[arg-type]
        origin=tuple(float(v) for v in rgba.origin),  # type: ignore[arg-type]
        progress=progress,
    )  # fmt: skip
    out = []
    for x, path in enumerate(paths, start=1):
        h = hashlib.sha256()
        with open(path, "rb") as f:
            while block := f.read(4 << 20):
                h.update(block)
        out.append(SpooledShare(x, path, h.hexdigest(), path.stat().st_size))
    return out, res.sharing_nonce


#: the publish folder's state file (what ``publish --resume`` continues)
STATE = "publish.json"


def default_spool(volume_id: str, manifest_path: str | Path | None) -> Path:
    """Where a publish keeps its share files until every datacenter stored its share:
    ``<manifest>.publish/`` beside the manifest, else ``<temp>/sharecast-publish/<id>``."""
    import tempfile

    if manifest_path is not None:
        m = Path(manifest_path)
        return m.with_name(m.name + ".publish")
    return Path(tempfile.gettempdir()) / "sharecast-publish" / volume_id


@dataclass(frozen=True)
class PublishState:
    """An unfinished publish (``publish.json`` in its folder): everything needed to resume
    it or roll it back. Public data only (ids, URLs, digests, geometry; the label, which
    only the manifest carries); the share files lie beside it."""

    volume_id: str
    sharing_nonce: str
    params: SchemeParams
    datacenters: tuple[tuple[str, str], ...]
    shares: tuple[SpooledShare, ...]
    label: str | None
    replace: bool
    shape: tuple[int, int, int]
    spacing: tuple[float, ...]
    origin: tuple[float, ...]
    manifest_path: str | None
    #: the share files are the caller's (``publish_files``): never removed
    keep_files: bool = False
    #: the volume's patient orientation ``D`` (rows), None: unknown (public geometry)
    direction: Any = None

    def save(self, folder: Path) -> None:
        d = {
            "format": "sharecast-publish",
            "version": 1,
            "volume_id": self.volume_id,
            "sharing_nonce": self.sharing_nonce,
            "params": self.params.to_dict(),
            "datacenters": [list(e) for e in self.datacenters],
            "shares": [
                {
                    "x": s.x,
                    "file": s.path.name if s.path.parent == folder else str(s.path.resolve()),
                    "sha256": s.sha256,
                    "bytes": s.nbytes,
                }
                for s in self.shares
            ],
            "keep_files": self.keep_files,
            "label": self.label,
            "replace": self.replace,
            "shape": list(self.shape),
            "spacing": list(self.spacing),
            "origin": list(self.origin),
            "manifest": self.manifest_path,
            "direction": None if self.direction is None else [list(r) for r in self.direction],
        }
        tmp = folder / (STATE + ".tmp")
        tmp.write_text(json.dumps(d, indent=1) + "\n")
        os.replace(tmp, folder / STATE)

    @classmethod
    def load(cls, folder: str | Path) -> PublishState:
        f = Path(folder)
        try:
            d = json.loads((f / STATE).read_text())
            if d.get("format") != "sharecast-publish" or d.get("version") != 1:
                raise ValueError("not a sharecast publish state")
            shares = tuple(
                SpooledShare(
                    int(s["x"]),
                    Path(s["file"]) if Path(s["file"]).is_absolute() else f / Path(s["file"]).name,
                    str(s["sha256"]),
                    int(s["bytes"]),
                )
                for s in d["shares"]
            )
            return cls(
                check_volume_id(d["volume_id"]),
                str(d["sharing_nonce"]),
                SchemeParams.from_dict(d["params"]),
                tuple((check_datacenter_id(a), check_url(b)) for a, b in d["datacenters"]),
                shares,
                d.get("label"),
                bool(d.get("replace", False)),
                (int(d["shape"][0]), int(d["shape"][1]), int(d["shape"][2])),
                tuple(float(v) for v in d["spacing"]),
                tuple(float(v) for v in d["origin"]),
                d.get("manifest"),
                bool(d.get("keep_files", False)),
                d.get("direction"),
            )
        except FileNotFoundError:
            raise ConfigError(f"{f} holds no unfinished publish ({STATE} is missing)") from None
        except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
            raise ConfigError(f"{f / STATE} is unreadable: {exc}") from None


def _finish(
    state: PublishState,
    folder: Path,
    owner: Any,
    timings: dict[str, float],
    *,
    ca: str | os.PathLike[str] | None,
    insecure_http: bool,
    timeout: float,
    transport: httpx.AsyncBaseTransport | None,
    bars: Progress | None,
) -> PublishResult:
    """Upload (or resume) every spooled share; on success sign the manifest and remove the
    folder. On failure: roll back on every datacenter when some refused for good (a retry
    cannot help), else keep everything for ``publish --resume`` and say so."""
    for sh in state.shares:
        if not sh.path.is_file() or sh.path.stat().st_size != sh.nbytes:
            raise ConfigError(f"{sh.path} is missing or changed: this publish cannot resume")
    t2 = time.perf_counter()
    try:
        uploads = asyncio.run(
            aupload_spooled(
                state.shares, state.datacenters, owner, state.volume_id,
                sharing_nonce=state.sharing_nonce, replace=state.replace, ca=ca,
                insecure_http=insecure_http, timeout=timeout, transport=transport, progress=bars,
            )
        )  # fmt: skip
    except UploadError as exc:
        if exc.refused:
            done = rollback(
                folder, key=owner, ca=ca, insecure_http=insecure_http, transport=transport
            )
            raise UploadError(
                f"{exc}; rolled back on every datacenter ("
                + ", ".join(f"{u}: {m}" for u, m in done.items())
                + ")",
                failures=exc.failures,
                refused=True,
                rolled_back=done,
            ) from None
        raise UploadError(
            f"{exc}; the shares and what each datacenter received are kept: resume with "
            f"`sharecast publish --resume {folder}` or undo with `--rollback {folder}`",
            failures=exc.failures,
            resume=str(folder),
        ) from None
    timings["upload_s"] = time.perf_counter() - t2
    share_geom = _Geometry(state.shape, state.spacing, state.origin)
    manifest = manifest_for(
        share_geom,
        state.params,
        state.volume_id,
        uploads,
        owner,
        label=state.label,
        direction=state.direction,
    )
    mp = state.manifest_path
    path = manifest.save(mp) if mp is not None else None
    _remove_folder(state, folder)
    return PublishResult(manifest, path, tuple(uploads), timings)


def _remove_folder(state: PublishState, folder: Path) -> None:
    """Remove a finished (or rolled back) publish folder, but never the caller's files."""
    if not state.keep_files:
        shutil.rmtree(folder, ignore_errors=True)
        return
    (folder / STATE).unlink(missing_ok=True)
    try:
        folder.rmdir()
    except OSError:
        pass


def publish_files(
    files: Sequence[str | Path],
    datacenters: Sequence[Endpoint],
    *,
    key: KeyArg = None,
    label: str | None = None,
    manifest_path: str | Path | None = None,
    replace: bool = False,
    ca: str | os.PathLike[str] | None = None,
    insecure_http: bool = False,
    progress: bool | Progress = True,
    timeout: float = 600.0,
    transport: httpx.AsyncBaseTransport | None = None,
    spool: str | Path | None = None,
) -> PublishResult:
    """Publish share files ``sharecast share`` wrote (``files[p]`` to datacenter ``p``,
    dense or sparse): streamed from disk with progress, resumable (:func:`resume`) and
    rolled back on a refusal like :func:`publish`; the files themselves are left alone.
    Their headers give the volume id, sharing nonce, parameters and geometry."""
    from .. import wire
    from ..schemes.files import params_from_header

    eps = [parse_endpoint(d) for d in datacenters]
    for _dc, u in eps:
        check_transport(u, insecure_http=insecure_http)
    if len(eps) != len(files):
        raise ConfigError(f"{len(files)} share files for {len(eps)} datacenters")
    owner = resolve_private_key(key, OWNER_KEY_ENV, "owner", "--key")
    heads = []
    spooled = []
    for i, name in enumerate(files, start=1):
        path = Path(name).resolve()
        try:
            with open(path, "rb") as f:
                h = wire.peek_header(f)
            params = params_from_header(h)
        except (OSError, wire.WireFormatError, ValueError) as exc:
            raise ConfigError(f"{path}: not a readable share volume ({exc})") from None
        if h.x != i:
            raise ConfigError(f"{path} holds share {h.x}, but datacenter {i} is to get share {i}")
        heads.append((h, params))
        digest = hashlib.sha256()
        with open(path, "rb") as f:
            while block := f.read(4 << 20):
                digest.update(block)
        spooled.append(SpooledShare(i, path, digest.hexdigest(), path.stat().st_size))
    h0, p0 = heads[0]
    for h, params in heads[1:]:
        if (h.volume_id, h.sharing_nonce, params) != (h0.volume_id, h0.sharing_nonce, p0):
            raise ConfigError("the share files belong to different volumes or sharings")
    if p0.n != len(eps):
        raise ConfigError(f"n = {p0.n} shares but {len(eps)} datacenters")
    vid = check_volume_id(h0.volume_id)
    if not re.fullmatch(r"[0-9a-f]{32}", vid):  # the id itself is not shown: it may be a name
        raise ConfigError(
            "the share files carry an owner-chosen volume id, not a random one (32 hex "
            "digits), and every datacenter would store and log it: share again with "
            "`sharecast share` (random ids) and put a human name in --label"
        )
    folder = Path(spool) if spool is not None else default_spool(vid, manifest_path)
    if (folder / STATE).exists():
        raise ConfigError(
            f"{folder} holds an unfinished publish: finish it with `sharecast publish "
            f"--resume {folder}` or undo it with `--rollback {folder}`"
        )
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    state = PublishState(
        vid, h0.sharing_nonce.hex() if h0.sharing_nonce else secrets.token_hex(16), p0,
        tuple(eps), tuple(spooled), label, replace, tuple(int(v) for v in h0.shape),  # type: ignore[arg-type]
        tuple(h0.spacing or (1.0, 1.0, 1.0)), tuple(h0.origin or (0.0, 0.0, 0.0)),
        None if manifest_path is None else str(manifest_path), True,
        _public_direction(Path(files[0]).resolve()),
    )  # fmt: skip
    state.save(folder)
    bars = _RichProgress() if progress is True else None
    upload_progress: Progress | None = bars if bars else (progress or None)  # type: ignore[assignment]
    with bars.p if bars else _Null():
        return _finish(
            state, folder, owner, {}, ca=ca, insecure_http=insecure_http, timeout=timeout,
            transport=transport, bars=upload_progress,
        )  # fmt: skip


def _public_direction(share_file: Path) -> Any:
    """``D`` from the ``params.json`` ``sharecast share`` wrote beside the share folders
    (or files), None when absent or unreadable (orientation unknown)."""
    for meta in (share_file.parent / "params.json", share_file.parent.parent / "params.json"):
        try:
            d = json.loads(meta.read_text()).get("direction")
        except (OSError, ValueError, AttributeError):
            continue
        return d if isinstance(d, list) else None
    return None


@dataclass(frozen=True)
class _Geometry:
    shape: tuple[int, int, int]
    spacing: tuple[float, ...]
    origin: tuple[float, ...]


def resume(
    folder: str | Path,
    *,
    key: KeyArg = None,
    ca: str | os.PathLike[str] | None = None,
    insecure_http: bool = False,
    progress: bool = True,
    timeout: float = 600.0,
    transport: httpx.AsyncBaseTransport | None = None,
) -> PublishResult:
    """Finish an interrupted :func:`publish` from its folder: each datacenter says how far
    its upload got and only the rest is sent (nothing for a share already stored)."""
    f = Path(folder)
    state = PublishState.load(f)
    owner = resolve_private_key(key, OWNER_KEY_ENV, "owner", "--key")
    bars = _RichProgress() if progress else None
    with bars.p if bars else _Null():
        return _finish(
            state, f, owner, {}, ca=ca, insecure_http=insecure_http, timeout=timeout,
            transport=transport, bars=bars,
        )  # fmt: skip


def rollback(
    folder: str | Path,
    *,
    key: KeyArg = None,
    ca: str | os.PathLike[str] | None = None,
    insecure_http: bool = False,
    transport: httpx.AsyncBaseTransport | None = None,
) -> dict[str, str]:
    """Undo an unfinished :func:`publish` on every datacenter (:func:`arollback`) and
    remove its folder once every datacenter answered."""
    f = Path(folder)
    state = PublishState.load(f)
    done = asyncio.run(
        arollback(
            state.volume_id, state.datacenters, key, [s.sha256 for s in state.shares],
            ca=ca, insecure_http=insecure_http, transport=transport,
        )
    )  # fmt: skip
    if not any(m.startswith("unreachable") for m in done.values()):
        _remove_folder(state, f)
    return done


def merge_presets(
    published: Sequence[tuple[str, PublishResult]],
    *,
    key: KeyArg = None,
    manifest_path: str | Path | None = None,
) -> Manifest:
    """One signed manifest for several presets of one volume, each published by
    :func:`publish` to the same datacenters (one sharing per preset): the first preset's
    manifest with ``presets`` naming every sharing's volume id, sharing nonce and upload
    digests; a client picks one per view (``ViewOptions.preset``) without any upload."""
    from dataclasses import replace

    from .manifest import PresetSharing

    if not published:
        raise ConfigError("no presets to merge")
    first = published[0][1].manifest
    for name, r in published:
        m = r.manifest
        if m.params != first.params or [d.id for d in m.datacenters] != [
            d.id for d in first.datacenters
        ]:
            raise ConfigError(f"preset {name!r} was shared differently or to other datacenters")
    sharings = tuple(
        PresetSharing(
            name,
            r.manifest.volume_id,
            r.manifest.sharing_nonce,
            tuple(d.volume_sha256 for d in r.manifest.datacenters),
        )
        for name, r in published
    )
    owner = resolve_private_key(key, OWNER_KEY_ENV, "owner", "key=")
    merged = replace(first, presets=sharings).sign(owner)
    if manifest_path is not None:
        merged.save(manifest_path)
    return merged


class _Null:
    def __enter__(self) -> _Null:
        return self

    def __exit__(
        self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        return None
