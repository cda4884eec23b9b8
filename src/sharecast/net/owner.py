"""The owner: pre-classify, share, upload share p to datacenter p, write the client manifest.

::

    from sharecast.net import publish
    res = publish(volume, ["http://dc1:8700", ...], owner_token=tok, scheme="mpvr", k=3,
                  preset="ct-bone", volume_id="head", manifest_path="head.manifest.json")
    res.manifest                      # what a client needs (no secrets, no tokens)

Nothing but share volumes leaves the owner: the plaintext colours, the polynomial
coefficients and the RGBA volume stay in this process. Uploads run concurrently (one
connection per datacenter), each body streamed from its wire encoding with a
``Content-Digest: sha-256`` the datacenter checks before accepting it; the encodings are
made one share at a time, so at most one int64 share volume beyond those not yet encoded is
alive (``release=True`` drops each share once it is encoded).
"""

from __future__ import annotations

import asyncio
import base64
import hashlib
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import httpx

from ..classify import RGBAVolume, classify
from ..schemes import SchemeParams, ShareVolume, default_params, share_volume
from ..schemes.files import encode_volume
from ..volume import Volume, load_volume
from .auth import bearer, check_token
from .errors import ConfigError, UploadError
from .manifest import DatacenterEntry, Manifest, check_url
from .store import check_volume_id
from .wireio import MEDIA_TYPE

SLICE = 1 << 20  # bytes per streamed body piece (and progress step)

Progress = Callable[[str, float, float], None]  # (task, completed, total)


@dataclass(frozen=True)
class UploadResult:
    """One datacenter's acceptance of its share volume."""

    url: str
    x: int
    nbytes: int
    seconds: float
    stored: dict


@dataclass(frozen=True)
class PublishResult:
    manifest: Manifest
    manifest_path: Path | None
    uploads: tuple[UploadResult, ...]
    timings: dict


def default_volume_id(source: str) -> str:
    """A valid volume id from a file name (``CT head.nii.gz`` -> ``CT-head``)."""
    name = Path(str(source)).name
    for ext in (
        ".gz",
        ".nii",
        ".nrrd",
        ".nhdr",
        ".raw",
        ".npy",
        ".npz",
        ".vtk",
        ".img",
        ".hdr",
        ".dcm",
    ):
        if name.lower().endswith(ext):
            name = name[: -len(ext)]
    name = re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip("-._")[:64]
    return name if name and name[0].isalnum() else "volume"


def prepare(
    volume: Volume | RGBAVolume | str | Path,
    *,
    preset: str | None = None,
    shading: bool = True,
    progress: Callable[[float], None] | None = None,
) -> RGBAVolume:
    """The pre-classified volume: an RGBAVolume as is; a Volume or file classified."""
    if isinstance(volume, RGBAVolume):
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


def _tokens(owner_token: str | Sequence[str], n: int) -> list[str]:
    toks = [owner_token] * n if isinstance(owner_token, str) else list(owner_token)
    if len(toks) != n:
        raise ConfigError(f"{len(toks)} owner tokens for {n} datacenters")
    return [check_token(t, "the owner token") for t in toks]


async def _upload_one(
    http: httpx.AsyncClient,
    url: str,
    token: str,
    shares: list,
    i: int,
    *,
    replace: bool,
    progress: Progress | None,
    encoding: asyncio.Semaphore,
) -> UploadResult:
    vid, x = shares[i].volume_id, shares[i].x
    async with encoding:  # one encoding at a time: each share is dropped before the next
        data = await asyncio.to_thread(encode_volume, shares[i])
        shares[i] = None
    digest = await asyncio.to_thread(lambda: hashlib.sha256(data).digest())
    task = f"share {x} -> {url}"
    total = len(data)

    async def body():
        view = memoryview(data)
        for off in range(0, total, SLICE):
            yield bytes(view[off : off + SLICE])
            if progress:
                progress(task, min(total, off + SLICE), total)

    headers = {
        **bearer(token),
        "Content-Type": MEDIA_TYPE,
        "Content-Length": str(total),
        "Content-Digest": f"sha-256=:{base64.b64encode(digest).decode()}:",
    }
    t0 = time.perf_counter()
    r = await http.put(
        f"{url}/v1/volumes/{vid}",
        params={"replace": str(replace).lower()},
        content=body(),
        headers=headers,
    )
    if r.status_code != 201:
        try:
            detail = r.json()["detail"]
        except (ValueError, KeyError, TypeError):
            detail = r.text[:200]
        raise UploadError(f"HTTP {r.status_code}: {detail}")
    return UploadResult(url, x, total, time.perf_counter() - t0, r.json())


async def aupload(
    shares: list[ShareVolume],
    urls: Sequence[str],
    owner_token: str | Sequence[str],
    *,
    replace: bool = False,
    release: bool = False,
    timeout: float = 600.0,
    transport: httpx.AsyncBaseTransport | None = None,
    progress: Progress | None = None,
) -> list[UploadResult]:
    """Upload ``shares[p]`` to ``urls[p]`` concurrently; raise :class:`UploadError` if any fails.

    ``release=True`` replaces each entry of ``shares`` by None once it is encoded (memory).
    """
    urls = [check_url(u) for u in urls]
    if len(urls) != len(shares):
        raise ConfigError(f"{len(shares)} share volumes for {len(urls)} datacenters")
    toks = _tokens(owner_token, len(urls))
    work = shares if release else list(shares)
    encoding = asyncio.Semaphore(1)
    async with httpx.AsyncClient(
        timeout=httpx.Timeout(timeout, connect=10.0), transport=transport
    ) as http:
        results = await asyncio.gather(
            *(
                _upload_one(
                    http, u, t, work, i, replace=replace, progress=progress, encoding=encoding
                )
                for i, (u, t) in enumerate(zip(urls, toks, strict=True))
            ),
            return_exceptions=True,
        )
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
    shares: Sequence[ShareVolume], urls: Sequence[str], *, client_token: str | None = None
) -> Manifest:
    """The manifest of ``shares`` uploaded to ``urls`` (share ``shares[p].x`` at ``urls[p]``)."""
    if not shares or len(shares) != len(urls):
        raise ConfigError(f"{len(shares)} share volumes for {len(urls)} datacenters")
    sv = shares[0]
    return Manifest(
        sv.volume_id,
        sv.params,
        tuple(DatacenterEntry(u, s.x) for u, s in zip(urls, shares, strict=True)),
        sv.shape,
        tuple(sv.spacing),
        tuple(sv.origin),
        client_token=client_token,
    )


def upload_shares(
    shares: list[ShareVolume], urls: Sequence[str], owner_token: str | Sequence[str], **kw
) -> list[UploadResult]:
    """Synchronous :func:`aupload`."""
    return asyncio.run(aupload(shares, urls, owner_token, **kw))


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

        def bytes_only(column):
            class Col(column):
                def render(self, task):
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
        self.tasks: dict[str, int] = {}

    def __call__(self, name: str, done: float, total: float, *, nbytes: bool = True) -> None:
        if name not in self.tasks:
            self.tasks[name] = self.p.add_task(name, total=total, bytes=nbytes)
        self.p.update(self.tasks[name], completed=done, total=total)

    def fraction(self, name: str) -> Callable[[float], None]:
        return lambda f: self(name, f, 1.0, nbytes=False)


def publish(
    volume: Volume | RGBAVolume | str | Path,
    datacenters: Sequence[str],
    *,
    owner_token: str | Sequence[str],
    scheme: str = "mpvr",
    k: int | None = None,
    n: int | None = None,
    params: SchemeParams | dict | None = None,
    preset: str | None = None,
    shading: bool = True,
    volume_id: str | None = None,
    manifest_path: str | Path | None = None,
    replace: bool = False,
    client_token: str | None = None,
    progress: bool = True,
    timeout: float = 600.0,
    transport: httpx.AsyncBaseTransport | None = None,
) -> PublishResult:
    """Pre-classify, share and upload a volume; return (and optionally write) its manifest.

    Args:
        volume: a :class:`Volume` (classified with ``preset``), an :class:`RGBAVolume`, or
            a volume file.
        datacenters: base URLs; datacenter p (1-based) receives share p.
        owner_token: one owner token for all, or one per datacenter.
        scheme, k, n: the sharing (n defaults to the number of datacenters; defaults as
            :func:`sharecast.schemes.default_params`); ``params`` gives the full
            :class:`SchemeParams` (or its extra keywords: ``{"d": 4, "f": 6}``) instead.
        volume_id: the id on the datacenters (default from the file name, or ``volume``).
        manifest_path: write the manifest there.
        client_token: include this client token in the manifest (only if asked).
        progress: rich progress bars on the terminal.
        transport: an httpx transport (tests record what is sent).

    Raises:
        UploadError: some datacenter refused or could not be reached.
    """
    urls = [check_url(u) for u in datacenters]
    if not urls:
        raise ConfigError("give at least one datacenter URL")
    if isinstance(params, SchemeParams):
        p = params
    else:
        p = default_params(scheme, k, n if n is not None else len(urls), **(params or {}))
    if p.n != len(urls):
        raise ConfigError(
            f"n = {p.n} shares but {len(urls)} datacenter URLs: give one URL per share"
        )
    src = volume if isinstance(volume, str | Path) else getattr(volume, "source", "")
    vid = check_volume_id(volume_id or default_volume_id(str(src) or "volume"))
    if client_token is not None:
        check_token(client_token, "the client token")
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
        shares = share_volume(
            rgba,
            p,
            volume_id=vid,
            progress=bars.fraction(f"share ({p.describe()})") if bars else None,
        )
        timings["share_s"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        uploads = asyncio.run(
            aupload(
                shares,
                urls,
                owner_token,
                replace=replace,
                release=True,
                timeout=timeout,
                transport=transport,
                progress=bars,
            )
        )
        timings["upload_s"] = time.perf_counter() - t2
    del shares
    manifest = Manifest(
        vid,
        p,
        tuple(DatacenterEntry(u, i + 1) for i, u in enumerate(urls)),
        rgba.alpha.shape,
        tuple(rgba.spacing),
        tuple(rgba.origin),
        client_token=client_token,
    )
    path = manifest.save(manifest_path) if manifest_path is not None else None
    return PublishResult(manifest, path, tuple(uploads), timings)


class _Null:
    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None
