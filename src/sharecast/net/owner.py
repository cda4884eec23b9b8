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
import os
import secrets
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
from .auth import OWNER_KEY_ENV, Signer, check_datacenter_id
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


async def _upload_one(
    http: httpx.AsyncClient,
    endpoint: tuple[str, str],
    signer: Signer,
    shares: list[ShareVolume | None],
    i: int,
    *,
    replace: bool,
    sharing_nonce: str,
    progress: Progress | None,
    encoding: asyncio.Semaphore,
) -> UploadResult:
    dc, url = endpoint
    sv = shares[i]
    assert sv is not None
    vid, x = sv.volume_id, sv.x
    if sv.sharing_nonce != sharing_nonce:  # the header carries the nonce (issue 9.5)
        sv = dataclasses.replace(sv, sharing_nonce=sharing_nonce)
    async with encoding:  # one encoding at a time: each share is dropped before the next
        data = await asyncio.to_thread(encode_volume, sv)
        shares[i] = None
        del sv
    digest = await asyncio.to_thread(lambda: hashlib.sha256(data).digest())
    task = f"share {x} -> {url}"
    total = len(data)

    async def body() -> AsyncIterator[bytes]:
        view = memoryview(data)
        for off in range(0, total, SLICE):
            yield bytes(view[off : off + SLICE])
            if progress:
                progress(task, min(total, off + SLICE), total)

    target = (
        f"{url}/v1/volumes/{quote(vid)}?replace={str(replace).lower()}"
        f"&sharing_nonce={sharing_nonce}"
    )
    headers = {
        **signer.headers("PUT", target, dc, digest),
        "Content-Type": MEDIA_TYPE,
        "Content-Length": str(total),
    }
    t0 = time.perf_counter()
    r = await http.put(target, content=body(), headers=headers)
    if r.status_code != 201:
        try:
            detail = r.json()["detail"]
        except (ValueError, KeyError, TypeError):
            detail = r.text[:200]
        raise UploadError(f"HTTP {r.status_code}: {detail}")
    stored = r.json()
    if stored.get("upload_sha256") != digest.hex():
        raise UploadError(f"{url} stored a different digest than the one uploaded")
    return UploadResult(
        url, dc, x, total, time.perf_counter() - t0, digest.hex(), sharing_nonce, stored
    )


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
) -> list[UploadResult]:
    """Upload ``shares[p]`` to datacenter ``p`` concurrently, each request signed by the
    owner's ``key`` for that datacenter's id; raise :class:`UploadError` if any fails.

    ``datacenters``: ``"ID=URL"`` strings or ``(id, url)`` pairs. ``sharing_nonce``: 32 hex
    digits stored with every share and written into its header (default: the one the
    share volumes carry from :func:`share_volume`, else fresh random). ``release=True``
    replaces each entry of ``shares`` (a list) by None once it is encoded (memory).
    """
    eps = [parse_endpoint(d) for d in datacenters]
    for _dc, u in eps:
        check_transport(u, insecure_http=insecure_http)
    if len(eps) != len(shares):
        raise ConfigError(f"{len(shares)} share volumes for {len(eps)} datacenters")
    signer = Signer(resolve_private_key(key, OWNER_KEY_ENV, "owner", "--key"))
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
    encoding = asyncio.Semaphore(1)
    async with httpx.AsyncClient(
        timeout=httpx.Timeout(timeout, connect=10.0), transport=transport, verify=ssl_context(ca)
    ) as http:
        results = await asyncio.gather(
            *(
                _upload_one(
                    http,
                    ep,
                    signer,
                    work,
                    i,
                    replace=replace,
                    sharing_nonce=nonce,
                    progress=progress,
                    encoding=encoding,
                )
                for i, ep in enumerate(eps)
            ),
            return_exceptions=True,
        )
    urls = [u for _dc, u in eps]
    failures = {}
    for u, res in zip(urls, results, strict=True):
        if isinstance(res, BaseException):
            if not isinstance(res, UploadError | httpx.HTTPError | OSError):
                raise res
            failures[u] = str(res) or type(res).__name__
    if failures:
        lines = "; ".join(f"{u}: {m}" for u, m in failures.items())
        raise UploadError(
            f"upload failed at {len(failures)} of {len(urls)} datacenter(s): {lines}",
            failures=failures,
        )
    return list(results)  # type: ignore[arg-type]


def manifest_for(
    share: ShareVolume | RGBAVolume | MuVolume,
    params: SchemeParams,
    volume_id: str,
    uploads: Sequence[UploadResult],
    key: KeyArg = None,
    *,
    label: str | None = None,
) -> Manifest:
    """The owner-signed manifest of a volume whose shares ``uploads`` went out.

    ``share``: any share volume of it (or the RGBA volume) for the geometry.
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
    )
    return m.sign(resolve_private_key(key, OWNER_KEY_ENV, "owner", "--key"))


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
    progress: bool = True,
    timeout: float = 600.0,
    transport: httpx.AsyncBaseTransport | None = None,
) -> PublishResult:
    """Pre-classify, share and upload a volume; return (and optionally write) its signed manifest.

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
        progress: rich progress bars on the terminal.
        transport: an httpx transport (tests record what is sent).

    Raises:
        UploadError: some datacenter refused or could not be reached.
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
    bars = _RichProgress() if progress else None
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    ctx = bars.p if bars else _Null()
    with ctx:
        rgba = prepare(
            volume,
            preset=preset,
            shading=shading,
            progress=bars.fraction("classify") if bars else None,
        )
        timings["classify_s"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        shares: list[ShareVolume | None] = list(
            share_volume(
                rgba,
                p,
                volume_id=vid,
                progress=bars.fraction(f"share ({p.describe()})") if bars else None,
            )
        )
        timings["share_s"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        uploads = asyncio.run(
            aupload(
                shares,
                eps,
                owner,
                replace=replace,
                release=True,
                ca=ca,
                insecure_http=insecure_http,
                timeout=timeout,
                transport=transport,
                progress=bars,
            )
        )
        timings["upload_s"] = time.perf_counter() - t2
    del shares
    manifest = manifest_for(rgba, p, vid, uploads, owner, label=label)
    path = manifest.save(manifest_path) if manifest_path is not None else None
    return PublishResult(manifest, path, tuple(uploads), timings)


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
