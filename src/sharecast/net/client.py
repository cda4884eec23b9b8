"""The client: ask the datacenters for share images concurrently and recover the view.

::

    from sharecast.net import Client
    with Client("head.manifest.json", key="me.key", owner_key="owner.pub", ca="ca.pem") as c:
        cam = c.camera(azimuth=30, elevation=15, width=512, height=512)
        res = c.view(cam, mode="verify")             # or mode="fast"
        res.rgb, res.alpha, res.verified, res.tampering, res.summary()

Modes (DESIGN §1, "Integrity and availability"):

``verify`` (default)  ask all n datacenters, each with the opacity, and wait for all of them
    within the deadline; then recover from every valid share image: detect, correct and
    name wrong datacenters as far as the scheme allows (SR-MPVR (3, 5) corrects and names
    one; SR-MSSS names one with m >= k + 2; SR-RSS (3, 4, 5) detects).
``fast``  ask k datacenters (the opacity from one of them only: it is the same in every
    share), ask another one as soon as one errors or times out (or, with ``hedge_after``,
    is slower than that), and recover as soon as k valid share images are in. With k
    shares nothing can be cross-checked: the image is not verified (and SR-MPVR's range
    check is no help: the default q is the first prime above the largest real colour).

Interactive use (the viewer): ``prefer=`` / ``avoid=`` (share indices) order the datacenters
a view asks — in fast mode the first k are asked; ``avoid`` ones last (e.g. those a verify
frame named as tampering), after the ones that failed in the last :data:`PENALTY_S` seconds
(:meth:`AsyncClient.order`). ``on_report=`` is called with each datacenter's
:class:`~.results.DatacenterReport` as its answer arrives (before the recovery, so
``tampering`` is not known yet). ``channel=`` makes views latest-request-wins: a view on a
channel cancels the one still in flight on it, which raises :class:`~.errors.Superseded`
(its HTTP streams are closed, and a datacenter withdraws a render still queued for a
request whose connection went away).

Before every view the manifest's signature is verified with the owner's public key
(``owner_key``); an unsigned or altered manifest is refused. Every request is signed with the
client's private key (``key``, or the file ``$SHARECAST_CLIENT_KEY`` names) for the one
datacenter id it goes to (:mod:`.auth`). Transport: :mod:`.transport` (``ca``,
``insecure_http``).

Every answer is checked before it is used: HTTP status, size (never more bytes are read than
the exact expected size), that the datacenter says it rendered from the volume digest (and
sharing nonce) the signed manifest lists and that the share image's own header carries that
sharing nonce (else ``wrong volume``, left out), wire checksum, and that its header matches
the request (share index, scheme parameters, volume, image size, opacity, the random nonce
the request carried, and the view hash of the camera and step asked for). A datacenter that
fails any check is reported as ``invalid`` and not used.

Every result carries the recovery's :class:`~sharecast.schemes.Guarantee` (``res.guarantee``:
verified / corrected / detected / unchecked, with the coalition it covers, in words): by
default the correction radius is the coalition-safe one for the share images received
(:mod:`sharecast.schemes._guarantee`), so no coalition of up to k − 1 datacenters can make a
wrong image come back verified or corrected where r ≥ 2k − 1; ``correct=t`` asks for more,
as a stated assumption.
:class:`ViewResult` says which datacenters answered, timed out, errored, sent invalid
answers or were named as tampering, and whether the image is verified; fewer than k
valid share images raise :class:`~.errors.NotEnoughShares`.
"""

from __future__ import annotations

import asyncio
import hashlib
import json
import os
import threading
import time
from collections.abc import Callable, Collection, Coroutine, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import httpx

from ..render import Camera, ViewOptions, orbit
from ..schemes import IncompatibleShares, ShareImage, get_scheme, recover, view_digest
from ..wire import WireFormatError
from .auth import CLIENT_KEY_ENV, Signer
from .errors import ConfigError, ManifestError, NotEnoughShares, Superseded
from .keys import PrivateKey, PublicKey, load_private_key, load_public_key
from .manifest import DatacenterEntry, Manifest
from .results import DatacenterReport, ViewResult
from .transport import check_transport, ssl_context
from .wireio import decode_image, image_size

T = TypeVar("T")
KeyArg = PrivateKey | str | os.PathLike[str] | None

MODES = ("verify", "fast")
#: seconds a datacenter that failed is asked last in fast mode
PENALTY_S = 30.0
#: answers up to this many bytes are decoded and recovered on the event loop (a thread hop
#: costs more than the work); larger ones in a worker thread
INLINE_BYTES = 1 << 18

ReportSink = Callable[[DatacenterReport], None]


@dataclass
class _Outcome:
    entry: DatacenterEntry
    status: str
    detail: str = ""
    image: ShareImage | None = None
    elapsed_ms: float | None = None
    nbytes: int = 0
    render_ms: float | None = None
    opacity: bool = False

    def report(self, named: Sequence[int] = ()) -> DatacenterReport:
        return DatacenterReport(
            self.entry.x,
            self.entry.url,
            self.status,
            self.detail,
            self.elapsed_ms,
            self.nbytes,
            self.render_ms,
            self.opacity,
            self.entry.x in named,
        )


def resolve_private_key(key: KeyArg, env: str, what: str, flag: str) -> PrivateKey:
    """A private key: given, loaded from the path given, or from the file ``$env`` names."""
    if isinstance(key, PrivateKey):
        return key
    path = key if key is not None else os.environ.get(env)
    if not path:
        raise ConfigError(f"no {what} key: give {flag} FILE or set {env} to the key file's path")
    return load_private_key(path)


def resolve_public_key(key: PublicKey | str | os.PathLike[str] | None) -> PublicKey:
    if isinstance(key, PublicKey):
        return key
    if key is None:
        raise ConfigError(
            "the owner's public key is needed to verify the manifest: give --owner-key FILE"
        )
    return load_public_key(key)


class AsyncClient:
    """The asyncio client (one per event loop); see the module docstring."""

    def __init__(
        self,
        manifest: Manifest | str | os.PathLike[str],
        *,
        key: KeyArg = None,
        owner_key: PublicKey | str | os.PathLike[str] | None = None,
        ca: str | os.PathLike[str] | None = None,
        insecure_http: bool = False,
        timeout: float = 30.0,
        connect_timeout: float = 5.0,
        transport: httpx.AsyncBaseTransport | None = None,
    ) -> None:
        self.owner_key = resolve_public_key(owner_key)
        m = manifest if isinstance(manifest, Manifest) else Manifest.load(manifest)
        self.manifest = m.verify(self.owner_key)
        for d in self.manifest.datacenters:
            check_transport(d.url, insecure_http=insecure_http)
        if not (timeout > 0 and connect_timeout > 0):
            raise ConfigError("timeouts must be positive")
        self.timeout = float(timeout)
        self._signer = Signer(resolve_private_key(key, CLIENT_KEY_ENV, "client", "--key"))
        self._http = httpx.AsyncClient(
            timeout=httpx.Timeout(timeout, connect=connect_timeout),
            transport=transport,
            verify=ssl_context(ca),
            limits=httpx.Limits(max_connections=64, max_keepalive_connections=32),
        )
        self._failed_at: dict[int, float] = {}
        self._channels: dict[str, asyncio.Task[Any]] = {}
        self._superseded: set[asyncio.Task[Any]] = set()

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    def camera(self, **kw: Any) -> Camera:
        """An orbit camera around the published volume (args of :func:`sharecast.render.orbit`)."""
        m = self.manifest
        return orbit(m.shape, m.spacing, m.origin, **kw)

    # -- one datacenter -----------------------------------------------------------------

    async def _fetch(
        self,
        entry: DatacenterEntry,
        camera: Camera,
        step: float | None,
        opacity: bool,
        view_id: str | None,
        timeout: float,
        options: ViewOptions | None = None,
    ) -> _Outcome:
        # a publication of several presets: the chosen preset's sharing (its volume id,
        # sharing nonce and upload digests, from the verified manifest)
        m = self.manifest.for_preset(options.preset if options is not None else "")
        entry = next(d for d in m.datacenters if d.x == entry.x)
        # a scheme without opacity (xray) answers every request without one
        expect_op = opacity and get_scheme(m.params.scheme).pre_classified
        nonce = os.urandom(16)
        view_hash = view_digest(camera, step, options)
        body: dict[str, Any] = {
            "camera": camera.to_dict(),
            "step": step,
            "opacity": opacity,
            "view_id": view_id,
            "nonce": nonce.hex(),
            "expect": {"x": entry.x, "params": m.params.to_dict()},
        }
        if options is not None:
            body["options"] = options.to_dict()
        expected = image_size(
            m.params,
            camera.width,
            camera.height,
            x=entry.x,
            volume_id=m.volume_id,
            with_opacity=expect_op,
            view_id=view_id,
            nonce=nonce,
            sharing_nonce=m.sharing_nonce,
            view_hash=view_hash,
        )
        url = f"{entry.url}/v1/volumes/{m.volume_id}/render"
        content = json.dumps(body).encode()
        headers = {
            **self._signer.headers("POST", url, entry.id, hashlib.sha256(content).digest()),
            "Content-Type": "application/json",
        }
        t0 = time.perf_counter()
        out = _Outcome(entry, "error", opacity=opacity)
        try:
            async with asyncio.timeout(timeout):
                async with self._http.stream("POST", url, content=content, headers=headers) as r:
                    if r.status_code != 200:
                        out.detail = f"HTTP {r.status_code}: {await _error_detail(r)}"
                        return out
                    wrong = _wrong_volume(r.headers, entry, m)
                    if wrong:
                        out.status, out.detail = "wrong volume", wrong
                        return out
                    buf = bytearray()
                    async for chunk in r.aiter_bytes():
                        buf += chunk
                        if len(buf) > expected:
                            out.status = "invalid"
                            out.detail = f"answer longer than the expected {expected} bytes"
                            return out
                    rms = r.headers.get("x-render-ms")
        except TimeoutError:
            out.status, out.detail = "timeout", f"no complete answer within {timeout:g} s"
            return out
        except httpx.ConnectError as exc:
            out.detail = f"unreachable or TLS refused ({exc})"
            return out
        except httpx.HTTPError as exc:
            out.detail = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            return out
        finally:
            out.elapsed_ms = (time.perf_counter() - t0) * 1e3
        out.nbytes = len(buf)
        try:
            out.render_ms = float(rms) if rms else None
        except ValueError:
            out.render_ms = None
        try:
            if len(buf) <= INLINE_BYTES:
                im, h = decode_image(buf, max_total_size=expected)
            else:
                im, h = await asyncio.to_thread(decode_image, buf, max_total_size=expected)
        except (WireFormatError, ValueError) as exc:
            out.status, out.detail = "invalid", f"not a valid share image: {exc}"
            return out
        if m.sharing_nonce and im.sharing_nonce != m.sharing_nonce:
            out.status = "wrong volume"
            out.detail = (
                "the share image is bound to another sharing (its header's sharing nonce "
                f"{im.sharing_nonce[:16] or 'none'}... is not the signed manifest's)"
            )
            return out
        problem = _mismatch(im, h.nonce, entry, m, camera, expect_op, nonce)
        if not problem and im.view_hash != view_hash:
            problem = (
                f"the share image is bound to another view (view hash "
                f"{im.view_hash[:16] or 'none'}..., this request's {view_hash[:16]}...)"
            )
        if problem:
            out.status, out.detail = "invalid", problem
            return out
        out.status, out.image = "ok", im
        return out

    def _note(self, o: _Outcome) -> None:
        if o.status in ("ok", "cancelled"):
            self._failed_at.pop(o.entry.x, None)
        else:
            self._failed_at[o.entry.x] = time.monotonic()

    def order(
        self, *, prefer: Sequence[int] = (), avoid: Collection[int] = ()
    ) -> list[DatacenterEntry]:
        """The order a view asks the datacenters in (fast mode: the first k, then the next
        as a hedge or when one fails): ``prefer`` (share indices, in that order), then the
        manifest order; datacenters that failed in the last :data:`PENALTY_S` seconds after
        those, and ``avoid`` last of all."""
        now = time.monotonic()
        fresh = {x for x, t in self._failed_at.items() if now - t < PENALTY_S}
        rank = {x: i for i, x in enumerate(prefer)}
        dcs = sorted(self.manifest.datacenters, key=lambda d: rank.get(d.x, len(rank)))
        avoid = set(avoid)

        def tier(d: DatacenterEntry) -> int:
            return 2 if d.x in avoid else 1 if d.x in fresh else 0

        return sorted(dcs, key=tier)  # stable: the preference holds within each tier

    # -- a frame ------------------------------------------------------------------------

    async def view(
        self,
        camera: Camera,
        *,
        mode: str = "verify",
        step: float | None = None,
        deadline: float | None = None,
        view_id: str | None = None,
        hedge_after: float | None = None,
        correct: int | None = None,
        options: ViewOptions | None = None,
        prefer: Sequence[int] = (),
        avoid: Collection[int] = (),
        on_report: ReportSink | None = None,
        channel: str | None = None,
    ) -> ViewResult:
        """Recover one view; see the module docstring for the modes.

        Args:
            camera: the view (its width and height are the image size).
            mode: ``"verify"`` or ``"fast"``.
            step: sampling step in world units (default: the smallest spacing).
            deadline: seconds to wait for all datacenters in verify mode (default the
                per-datacenter timeout).
            view_id: optional id echoed in the share image headers.
            hedge_after: fast mode: also ask one more datacenter when fewer than k answers
                are in after this many seconds.
            correct: correction radius t (default: coalition-safe for the r share images
                that arrive, :func:`sharecast.schemes.safe_correction`); more is an explicit
                assumption that at most t datacenters are faulty, stated in the result.
            options: view-time controls (:class:`sharecast.render.ViewOptions`: crop box,
                clip planes, opacity scale / curve, jitter, τ, preset), all public, sent
                with every render request; no re-sharing or upload.
            prefer: share indices to ask first, in this order (:meth:`order`).
            avoid: share indices to ask last (:meth:`order`).
            on_report: called with each datacenter's report as its answer arrives (on the
                client's event loop; it must not block or raise).
            channel: latest request wins: a newer view on the same channel cancels this
                one while it is in flight (it then raises :class:`Superseded`).

        Raises:
            NotEnoughShares: fewer than k valid share images arrived.
            Superseded: a newer view on ``channel`` began before this one finished.
        """
        if mode not in MODES:
            raise ConfigError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        view = self._view(
            camera,
            mode,
            step,
            deadline,
            view_id,
            hedge_after,
            correct,
            options,
            self.order(prefer=prefer, avoid=avoid),
            on_report,
        )
        if channel is None:
            return await view
        me = asyncio.current_task()
        assert me is not None
        old = self._channels.get(channel)
        if old is not None and old is not me and not old.done():
            self._superseded.add(old)
            old.cancel()
        self._channels[channel] = me
        try:
            return await view
        except asyncio.CancelledError:
            if me not in self._superseded:
                raise
            self._superseded.discard(me)
            me.uncancel()
            raise Superseded(f"a newer view on channel {channel!r} began") from None
        finally:
            self._superseded.discard(me)
            if self._channels.get(channel) is me:
                del self._channels[channel]

    async def _view(
        self,
        camera: Camera,
        mode: str,
        step: float | None,
        deadline: float | None,
        view_id: str | None,
        hedge_after: float | None,
        correct: int | None,
        options: ViewOptions | None,
        order: list[DatacenterEntry],
        on_report: ReportSink | None,
    ) -> ViewResult:
        self.manifest.verify(self.owner_key)  # before every view
        if options is not None and options.preset:
            try:
                self.manifest.for_preset(options.preset)
            except ManifestError as exc:
                raise ConfigError(str(exc)) from None
        t0 = time.perf_counter()
        if mode == "verify":
            outs = await self._gather(
                order,
                camera,
                step,
                view_id,
                min(self.timeout, deadline or self.timeout),
                options=options,
                on_report=on_report,
            )
        else:
            outs = await self._fast(
                order, camera, step, view_id, hedge_after, options=options, on_report=on_report
            )
        return await self._finish(outs, mode, camera, t0, correct)

    async def _fetch_noted(
        self,
        entry: DatacenterEntry,
        camera: Camera,
        step: float | None,
        opacity: bool,
        view_id: str | None,
        timeout: float,
        options: ViewOptions | None,
        on_report: ReportSink | None,
    ) -> _Outcome:
        """:meth:`_fetch`, then remember a failure and tell ``on_report``."""
        o = await self._fetch(entry, camera, step, opacity, view_id, timeout, options)
        self._note(o)
        if on_report is not None:
            on_report(o.report())
        return o

    async def _gather(
        self,
        entries: Sequence[DatacenterEntry],
        camera: Camera,
        step: float | None,
        view_id: str | None,
        timeout: float,
        *,
        options: ViewOptions | None = None,
        on_report: ReportSink | None = None,
    ) -> list[_Outcome]:
        outs = await asyncio.gather(
            *(
                self._fetch_noted(e, camera, step, True, view_id, timeout, options, on_report)
                for e in entries
            )
        )
        return list(outs)

    async def _fast(
        self,
        order: list[DatacenterEntry],
        camera: Camera,
        step: float | None,
        view_id: str | None,
        hedge_after: float | None,
        *,
        options: ViewOptions | None = None,
        on_report: ReportSink | None = None,
    ) -> list[_Outcome]:
        k = self.manifest.params.k
        queue = list(order)
        inflight: dict[asyncio.Task[_Outcome], _Outcome] = {}
        done_outs: list[_Outcome] = []

        def launch(opacity: bool) -> None:
            e = queue.pop(0)
            t = asyncio.create_task(
                self._fetch_noted(
                    e, camera, step, opacity, view_id, self.timeout, options, on_report
                )
            )
            inflight[t] = _Outcome(e, "cancelled", "not needed: k shares were in", opacity=opacity)

        def ok() -> list[_Outcome]:
            return [o for o in done_outs if o.status == "ok"]

        def opacity_covered() -> bool:
            return any(o.opacity for o in ok()) or any(o.opacity for o in inflight.values())

        for i in range(min(k, len(queue))):
            launch(i == 0)
        try:
            while len(ok()) < k or not any(o.opacity for o in ok()):
                if len(ok()) >= k and not opacity_covered():
                    if not queue:  # every datacenter is in: ask a good one for the opacity
                        queue.append(ok()[0].entry)
                        done_outs.remove(ok()[0])
                    launch(True)
                if not inflight:
                    break
                have_opacity = any(o.opacity for o in ok())
                stuck = len(ok()) >= k and not have_opacity  # the opacity is still out
                wait = hedge_after if (hedge_after and (queue or stuck)) else None
                done, _ = await asyncio.wait(
                    inflight, timeout=wait, return_when=asyncio.FIRST_COMPLETED
                )
                if not done:  # hedge: the slow one may hold the opacity, so ask for it too
                    if not queue:
                        queue.append(ok()[0].entry)
                        done_outs.remove(ok()[0])
                    launch(not have_opacity)
                    continue
                for t in done:
                    inflight.pop(t)
                    o = t.result()
                    done_outs.append(o)
                    if o.status != "ok" and queue and len(ok()) + len(inflight) < k:
                        launch(not opacity_covered())
                if len(ok()) + len(inflight) < k and queue:
                    launch(not opacity_covered())
        finally:
            for t, placeholder in inflight.items():
                t.cancel()
                done_outs.append(placeholder)
        asked = {o.entry.x for o in done_outs}
        return done_outs + [_Outcome(e, "not asked") for e in queue if e.x not in asked]

    async def _finish(
        self,
        outs: list[_Outcome],
        mode: str,
        camera: Camera,
        t0: float,
        correct: int | None = None,
    ) -> ViewResult:
        order = {d.x: i for i, d in enumerate(self.manifest.datacenters)}
        outs = sorted(outs, key=lambda o: order[o.entry.x])
        good = [o.image for o in outs if o.status == "ok" and o.image is not None]
        k = self.manifest.params.k
        if len(good) < k or not any(o.opacity for o in outs if o.status == "ok"):
            lines = "; ".join(
                f"share {o.entry.x} ({o.entry.url}): {o.status}"
                + (f" - {o.detail}" if o.detail else "")
                for o in outs
            )
            raise NotEnoughShares(
                f"{len(good)} valid share image(s), k = {k} needed (with the "
                f"opacity from at least one): {lines}",
                reports=[o.report() for o in outs],
            )
        try:
            if sum(o.nbytes for o in outs) <= INLINE_BYTES:
                rec = recover(good, verify=True, correct=correct)
            else:
                rec = await asyncio.to_thread(recover, good, verify=True, correct=correct)
        except IncompatibleShares as exc:  # pragma: no cover - each answer was checked
            raise NotEnoughShares(
                f"the valid share images do not belong together: {exc}",
                reports=[o.report() for o in outs],
            ) from None
        reports = tuple(o.report(rec.named) for o in outs)
        return ViewResult(
            rec,
            mode,
            reports,
            (time.perf_counter() - t0) * 1e3,
            camera,
            tuple(sorted(good, key=lambda im: im.x)),
        )


async def _error_detail(r: httpx.Response) -> str:
    raw = b""
    async for chunk in r.aiter_bytes():
        raw += chunk
        if len(raw) > 16384:
            break
    try:
        return str(json.loads(raw)["detail"])[:500]
    except (ValueError, KeyError, TypeError):
        return raw[:200].decode("utf-8", "replace") or r.reason_phrase


def _wrong_volume(headers: httpx.Headers, entry: DatacenterEntry, m: Manifest) -> str:
    """Why the datacenter's named volume is not the one the signed manifest lists, or ``""``."""
    got = headers.get("x-sharecast-volume-digest", "")
    if entry.volume_sha256 and got != entry.volume_sha256:
        return (
            f"serves a different volume: rendered from upload digest {got[:16] or 'none'}..., "
            f"the signed manifest lists {entry.volume_sha256[:16]}..."
        )
    nonce = headers.get("x-sharecast-sharing-nonce", "")
    if m.sharing_nonce and nonce != m.sharing_nonce:
        return "serves a different sharing (its sharing nonce is not the manifest's)"
    dc = headers.get("x-sharecast-datacenter", "")
    if dc != entry.id:
        return f"answered as datacenter {dc!r}, the manifest lists {entry.id!r}"
    return ""


def _mismatch(
    im: ShareImage,
    nonce: bytes | None,
    entry: DatacenterEntry,
    m: Manifest,
    camera: Camera,
    opacity: bool,
    sent: bytes,
) -> str:
    """Why a decoded answer does not belong to the request, or ``""``."""
    if nonce != sent:
        return "the answer does not carry this request's nonce"
    if im.x != entry.x:
        return f"answer is share {im.x}, expected share {entry.x}"
    if im.params != m.params:
        return f"answer is {im.params.describe()}, the manifest says {m.params.describe()}"
    if im.volume_id != m.volume_id:
        return f"answer is for volume {im.volume_id!r}"
    if im.values.shape[:2] != (camera.height, camera.width):
        return f"answer is {im.values.shape[1]}x{im.values.shape[0]} pixels"
    if (im.opacity is not None) != opacity:
        return "answer's opacity does not match the request"
    return ""


class Client:
    """Synchronous client: an :class:`AsyncClient` on a private event-loop thread.

    Keeps its connections open between frames; ``close()`` (or ``with``) ends the thread.
    Arguments as :class:`AsyncClient`.
    """

    def __init__(self, manifest: Manifest | str | os.PathLike[str], **kw: Any) -> None:
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(
            target=self._loop.run_forever, daemon=True, name="sharecast-client"
        )
        self._thread.start()
        try:
            self._client = AsyncClient(manifest, **kw)
        except BaseException:
            self._stop_loop()
            raise
        self.manifest = self._client.manifest

    def _run(self, coro: Coroutine[Any, Any, T]) -> T:
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result()

    def camera(self, **kw: Any) -> Camera:
        return self._client.camera(**kw)

    def view(self, camera: Camera, **kw: Any) -> ViewResult:
        """Recover one view (arguments of :meth:`AsyncClient.view`)."""
        return self._run(self._client.view(camera, **kw))

    def _stop_loop(self) -> None:
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10.0)
        self._loop.close()

    def close(self) -> None:
        if self._loop.is_closed():
            return
        self._run(self._client.aclose())
        self._stop_loop()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
