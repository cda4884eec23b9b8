"""The datacenter's HTTP API (FastAPI): :func:`create_app`.

==========================================  =======  ===========================================
endpoint                                    signer   answer
==========================================  =======  ===========================================
``GET /v1/health``                          none     ``{"status": "ok"|"degraded", "ready": ...,
                                                     "datacenter": id, "unavailable": [...]}``
``GET /v1/volumes``                         owner    ``{"volumes": [info, ...]}``
``GET /v1/volumes/{id}``                    owner    info (id, share x, scheme parameters, ...)
``PUT /v1/volumes/{id}[?replace=true]       owner    201 + info; body: a share volume in the
[&sharing_nonce=HEX32]``                             wire format, streamed to disk; its SHA-256
                                                     is the signed ``Content-Digest``
``GET /v1/uploads/{id}?upload_sha256=H``    owner    ``{"received": N, "stored": bool}``: how
                                                     far an upload of that digest got
``DELETE /v1/uploads/{id}``                 owner    forget its kept partial uploads (rollback)
``DELETE /v1/volumes/{id}``                 owner    info of the deleted volume
``POST /v1/volumes/{id}/render``            client   the share image in the wire format
                                                     (``application/vnd.sharecast.share``), with
                                                     ``X-Render-Ms`` / ``X-Queue-Ms`` and
                                                     ``X-Sharecast-Volume-Digest`` (SHA-256 of
                                                     the upload it was rendered from),
                                                     ``X-Sharecast-Sharing-Nonce``,
                                                     ``X-Sharecast-Datacenter``; body: a JSON
                                                     :class:`~.models.RenderRequest`
==========================================  =======  ===========================================

Every request but health is signed (:mod:`.auth`): by the owner's key for the owner endpoints,
by a client key for render. Every refusal is a :class:`~.errors.Refused` answered as
``{"detail": "..."}`` with **one** log line (no traceback; the connection stays usable): 400
malformed body / JSON / digest, 401 signature (missing, bad, other datacenter, stale, replayed,
unknown or revoked key), 403 the other role's key, 404 unknown volume, 409 exists or does not
match the manifest, 413 over a cap, 415 wrong content type, 422 invalid values (camera,
parameters, ids, cost), 429 this client has too many renders admitted, 503 render queue full
(``Retry-After``) or a damaged stored volume (named), 507 the disk is full.

The OpenAPI schema is served (unsigned, it is public) at ``GET /v1/openapi.json``.

Every response carries ``Cache-Control: no-store`` and ``X-Content-Type-Options: nosniff``
(and ``Strict-Transport-Security`` under TLS); uvicorn sends no ``server`` banner.

Uploads are checked from their header before the body is read (kind, volume id, scheme
parameters, geometry, size caps), written to the store's ``tmp/`` while their SHA-256 is
computed, decoded (BLAKE2b digests verified) and only then committed; a failed or
interrupted upload leaves nothing visible. A sparse (version-2) upload is decoded while it
arrives and written brick by brick (:class:`~.service.StreamIngest`: bounded memory); a
dense (version-1) one is decoded whole at the end.

Resumable uploads: ``PUT …?upload_sha256=H&offset=N`` names the SHA-256 of the whole share
file; the received bytes are kept under ``tmp/resume/<id>~H.part`` when the body ends early
(a dropped connection, a killed owner, a restarted datacenter) and ``offset=N`` continues
exactly there (409 with ``X-Sharecast-Received`` when N is not what is kept). Each request's
``Content-Digest`` covers its own body; the whole file must then have the SHA-256 H.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import hashlib
import logging
import re
import time
from collections.abc import AsyncIterator, Awaitable, Callable, MutableMapping
from contextlib import asynccontextmanager
from pathlib import Path
from typing import IO, Any, TypeVar

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import JSONResponse, Response
from pydantic import ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.requests import ClientDisconnect

from .. import wire
from .auth import EMPTY_SHA256, Principal, Role, Verifier
from .errors import (
    CorruptVolume,
    InvalidVolumeId,
    Refused,
    StoreError,
    StoreFull,
    VolumeExists,
    VolumeNotFound,
)
from .models import RenderRequest, describe_validation
from .service import Datacenter, StreamIngest
from .store import check_volume_id
from .wireio import MEDIA_TYPE

log = logging.getLogger("sharecast.datacenter")
WRITE_BATCH = 4 << 20
_NONCE_RE = re.compile(r"[0-9a-f]{32}")
_SHA_RE = re.compile(r"[0-9a-f]{64}")

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]
T = TypeVar("T")


def _detail(status: int, detail: str, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse({"detail": detail}, status_code=status, headers=headers)


class SecurityHeaders:
    """ASGI middleware: ``Cache-Control: no-store``, ``nosniff`` (and HSTS) on every answer."""

    def __init__(self, app: ASGIApp, hsts: bool = False) -> None:
        self.app = app
        self.extra = [(b"cache-control", b"no-store"), (b"x-content-type-options", b"nosniff")]
        if hsts:
            self.extra.append((b"strict-transport-security", b"max-age=31536000"))

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                names = {k.lower() for k, _ in message.get("headers", [])}
                add = [(k, v) for k, v in self.extra if k not in names]
                message = {**message, "headers": [*message.get("headers", []), *add]}
            await send(message)

        await self.app(scope, receive, send_with_headers)


def _signed_path(request: Request) -> str:
    """The path with query exactly as the client sent it (what its signature covers)."""
    raw = request.scope.get("raw_path") or request.scope["path"].encode()
    qs = request.scope.get("query_string") or b""
    path = raw.decode("latin-1")
    return f"{path}?{qs.decode('latin-1')}" if qs else path


def _write_batch(
    f: IO[bytes], parts: list[bytes], *digests: Any, ingest: StreamIngest | None = None
) -> None:
    for part in parts:
        f.write(part)
        for d in digests:
            d.update(part)
    f.flush()
    if ingest is not None and parts:
        ingest.feed(b"".join(parts))


async def _flush(
    f: IO[bytes], parts: list[bytes], *digests: Any, ingest: StreamIngest | None = None
) -> None:
    """Write a batch (and decode it into bricks) off the event loop; a full disk is
    :class:`StoreFull` (507)."""
    try:
        await asyncio.to_thread(_write_batch, f, parts, *digests, ingest=ingest)
    except OSError as exc:
        if exc.errno == errno.ENOSPC:
            raise StoreFull(
                "no space left on the datacenter's disk for this upload; nothing was stored"
            ) from None
        raise


def _prefix(path: Path, offset: int) -> tuple[bytes, Any]:
    """The first header bytes of a kept partial upload and the SHA-256 state of its
    ``offset`` bytes (read once, 4 MiB at a time)."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        head = f.read(wire.MAX_SPARSE_HEADER_SIZE)
        digest.update(head)
        while block := f.read(4 << 20):
            digest.update(block)
    return head, digest


def _replay(path: Path, ingest: StreamIngest) -> None:
    """Feed a kept partial upload to a new ingest (a resumed upload re-decodes what the
    interrupted one had received; its bricks are written again)."""
    with open(path, "rb") as f:
        while block := f.read(WRITE_BATCH):
            ingest.feed(block)


async def _receive_upload(
    request: Request,
    dc: Datacenter,
    volume_id: str,
    path: Path,
    offset: int = 0,
    start: Callable[[wire.WireHeader], StreamIngest | None] | None = None,
) -> tuple[wire.WireHeader, int, str, str, StreamIngest | None]:
    """Stream an upload body to ``path`` (appended after its ``offset`` bytes kept from an
    interrupted upload); ``(header, total bytes, this body's sha256, whole file's sha256,
    the stream ingest)``. Refuses early (header checks before the body is stored). Once
    the header is known, ``start(header)`` may return a :class:`StreamIngest` that is fed
    every byte in order (the kept ones first) while the body arrives."""
    cap = dc.limits.max_upload_bytes
    declared = request.headers.get("content-length")
    if declared is not None:
        if not declared.isdigit():
            raise Refused(400, f"malformed Content-Length {declared!r}")
        if offset + int(declared) > cap:
            raise Refused(
                413,
                f"upload of {offset + int(declared)} bytes is over this datacenter's cap of "
                f"{cap} bytes",
            )
    head: bytearray | None = bytearray()
    header: wire.WireHeader | None = None
    whole = hashlib.sha256()
    if offset:
        kept, whole = await asyncio.to_thread(_prefix, path, offset)
        head = bytearray(kept)
    total = offset
    digest = hashlib.sha256()
    batch: list[bytes] = []
    batch_len = 0

    ingest: StreamIngest | None = None

    def check_header() -> None:
        nonlocal header
        assert head is not None
        try:
            header = wire.peek_header(bytes(head), max_total_size=cap)
        except wire.Truncated:
            if len(head) <= wire.MAX_SPARSE_HEADER_SIZE:
                return
            raise Refused(400, "share volume header does not parse") from None
        except wire.TooLarge as exc:
            raise Refused(413, f"share volume too large: {exc}") from None
        except wire.WireFormatError as exc:
            status = 422 if isinstance(exc, wire.BadParameter) else 400
            raise Refused(status, f"invalid share volume header: {exc}") from None
        dc.check_upload_header(header, volume_id)
        if declared is not None and offset + int(declared) != header.total_size:
            raise Refused(
                400,
                f"Content-Length is {declared} (after {offset} bytes kept) but the share "
                f"volume's header declares {header.total_size} bytes",
            )

    if offset:
        check_header()
        head = None
        if header is not None and start is not None:
            ingest = start(header)
            if ingest is not None:
                await asyncio.to_thread(_replay, path, ingest)
    try:
        with open(path, "ab" if offset else "wb") as f:
            async for chunk in request.stream():
                if not chunk:
                    continue
                total += len(chunk)
                if header is None:
                    assert head is not None
                    head += chunk
                    check_header()
                    if header is None:
                        continue
                    chunk, head = bytes(head), None
                    if start is not None:
                        ingest = start(header)
                if total > header.total_size:
                    raise Refused(
                        400,
                        f"body is longer than the {header.total_size} bytes its header declares",
                    )
                batch.append(chunk)
                batch_len += len(chunk)
                if batch_len >= WRITE_BATCH:
                    await _flush(f, batch, digest, whole, ingest=ingest)
                    batch, batch_len = [], 0
            await _flush(f, batch, digest, whole, ingest=ingest)
    except BaseException:
        if ingest is not None:
            ingest.abort()
        raise
    if header is None:
        raise Refused(400, f"body of {total} bytes ends inside the share volume header")
    if total < header.total_size:
        raise Interrupted(
            400,
            f"body ended after {total} of the {header.total_size} bytes "
            "its header declares (interrupted upload?)",
            received=total,
        )
    return header, total, digest.hexdigest(), whole.hexdigest(), ingest


class Interrupted(Refused):
    """An upload body that ended early; ``received`` bytes are on disk."""

    def __init__(self, status: int, detail: str, *, received: int) -> None:
        super().__init__(status, detail)
        self.received = received


async def _disconnected(receive: Receive) -> None:
    """Return once the client has gone away (its ``http.disconnect``; the body is read)."""
    while True:
        if (await receive())["type"] == "http.disconnect":
            return
        await asyncio.sleep(0.05)  # not a disconnect: never spin


async def _unless_gone(request: Request, work: Awaitable[T]) -> T | None:
    """``await work``, or cancel it and return None if the client disconnects first: a
    render still queued in the pool is withdrawn (:meth:`~.pool.WorkerPool.run`); one
    already running finishes in its thread, its answer unsent."""
    job = asyncio.ensure_future(work)
    gone = asyncio.ensure_future(_disconnected(request.receive))
    try:
        await asyncio.wait({job, gone}, return_when=asyncio.FIRST_COMPLETED)
    except BaseException:  # this handler was cancelled itself
        job.cancel()
        gone.cancel()
        raise
    gone.cancel()
    if job.done():
        return job.result()
    job.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await job
    return None


async def _read_limited(request: Request, cap: int) -> bytes:
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > cap:
        raise Refused(413, f"request body of {declared} bytes is over the {cap}-byte cap")
    out = bytearray()
    async for chunk in request.stream():
        out += chunk
        if len(out) > cap:
            raise Refused(413, f"request body is over the {cap}-byte cap")
    return bytes(out)


def create_app(
    dc: Datacenter,
    verifier: Verifier,
    *,
    tls: bool = False,
    warm_up: bool = True,
    preload: bool = False,
    close_on_shutdown: bool = True,
) -> FastAPI:
    """The FastAPI app serving ``dc``; startup warms the kernels (and preloads volumes).

    ``verifier`` checks the signed requests (:mod:`.auth`); ``tls`` adds HSTS.
    """

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        async def start() -> None:
            try:
                if preload:
                    await asyncio.to_thread(dc.preload)
                if warm_up:
                    await dc.renders.run(dc.warm_up)
                dc.ready = True
            except Exception:  # the service stays up and says it is not ready
                log.exception("warm-up failed")

        task = asyncio.create_task(start())
        try:
            yield
        finally:
            task.cancel()
            if close_on_shutdown:
                dc.close()

    app = FastAPI(
        title="sharecast datacenter",
        version="1",
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
        openapi_url="/v1/openapi.json",
    )
    upload_slots = asyncio.Semaphore(dc.limits.max_pending_uploads)

    def auth(request: Request, role: Role, *, empty_body: bool = False) -> Principal:
        who = verifier.verify(request.method, _signed_path(request), request.headers, role)
        if empty_body and who.body_sha256 != EMPTY_SHA256:
            raise Refused(400, "this request has no body, but its Content-Digest is not empty")
        return who

    def refused(request: Request, status: int, detail: str) -> None:
        level = logging.WARNING if status in (401, 403) or status >= 500 else logging.INFO
        log.log(level, "refused %s %s: %d %s", request.method, request.url.path, status, detail)

    # -- error mapping (one log line each, never a traceback) ---------------------------

    @app.exception_handler(Refused)
    async def _refused(request: Request, exc: Refused) -> JSONResponse:
        refused(request, exc.status, exc.detail)
        return _detail(exc.status, exc.detail, exc.headers or None)

    @app.exception_handler(StoreError)
    async def _store(request: Request, exc: StoreError) -> JSONResponse:
        codes = {VolumeNotFound: 404, VolumeExists: 409, InvalidVolumeId: 422, StoreFull: 507}
        status = 503 if isinstance(exc, CorruptVolume) else codes.get(type(exc), 500)
        if isinstance(exc, CorruptVolume):
            log.error("refused %s %s: %s", request.method, request.url.path, exc)
        else:
            refused(request, status, str(exc))
        return _detail(status, str(exc))

    @app.exception_handler(ClientDisconnect)
    async def _gone(request: Request, _exc: ClientDisconnect) -> Response:
        log.info("%s %s: the client disconnected mid-body", request.method, request.url.path)
        return Response(status_code=400)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        parts = [
            f"{'.'.join(str(p) for p in e.get('loc', ()))}: {e.get('msg')}"
            for e in exc.errors()[:5]
        ]
        detail = "invalid request: " + "; ".join(parts)
        refused(request, 422, detail)
        return _detail(422, detail)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        refused(request, exc.status_code, str(exc.detail))
        return _detail(exc.status_code, str(exc.detail), getattr(exc, "headers", None))

    @app.exception_handler(Exception)
    async def _crash(_r: Request, exc: Exception) -> JSONResponse:
        log.exception("internal error")
        headers = {k.decode(): v.decode() for k, v in SecurityHeaders(app, tls).extra}
        return _detail(500, f"internal error: {type(exc).__name__}", headers)

    # -- endpoints ----------------------------------------------------------------------

    @app.get("/v1/health")
    async def health() -> dict[str, Any]:
        out = await asyncio.to_thread(dc.health)
        out["datacenter"] = verifier.datacenter
        out["tls"] = tls
        return out

    @app.get("/v1/volumes")
    async def list_volumes(request: Request) -> dict[str, Any]:
        auth(request, "owner", empty_body=True)
        return {"volumes": [i.public() for i in dc.store.infos()]}

    @app.get("/v1/volumes/{volume_id}")
    async def get_volume(volume_id: str, request: Request) -> dict[str, Any]:
        auth(request, "owner", empty_body=True)
        return dc.store.info(check_volume_id(volume_id)).public()

    @app.delete("/v1/volumes/{volume_id}")
    async def delete_volume(volume_id: str, request: Request) -> dict[str, Any]:
        auth(request, "owner", empty_body=True)
        info = await asyncio.to_thread(dc.delete, check_volume_id(volume_id))
        return info.public()

    @app.put("/v1/volumes/{volume_id}", status_code=201)
    async def upload(
        volume_id: str,
        request: Request,
        replace: bool = False,
        sharing_nonce: str = "",
        upload_sha256: str = "",
        offset: int = 0,
    ) -> Any:
        want = auth(request, "owner").body_sha256
        check_volume_id(volume_id)
        if sharing_nonce and not _NONCE_RE.fullmatch(sharing_nonce):
            raise Refused(422, "sharing_nonce must be 32 lower-case hex digits")
        resumable = bool(upload_sha256)
        if resumable and not _SHA_RE.fullmatch(upload_sha256):
            raise Refused(422, "upload_sha256 must be 64 lower-case hex digits")
        if offset < 0 or (offset and not resumable):
            raise Refused(422, "offset needs upload_sha256 and must be >= 0")
        if volume_id in dc.store and not replace:
            raise VolumeExists(
                f"volume {volume_id!r} is already stored; delete it first or "
                "upload with ?replace=true"
            )
        try:
            await asyncio.wait_for(upload_slots.acquire(), dc.limits.queue_wait_s)
        except TimeoutError:
            raise Refused(
                503, "another upload is in progress; try again later", headers={"Retry-After": "5"}
            ) from None
        path = dc.store.partial_path(volume_id, upload_sha256) if resumable else None
        keep = False
        try:
            if path is None:
                path = dc.store.temp_path(".upload")
            else:
                path.parent.mkdir(exist_ok=True)
                have = path.stat().st_size if path.exists() else 0
                if have != offset:
                    keep = True
                    raise Refused(
                        409,
                        f"this datacenter holds {have} bytes of that upload, not {offset}: "
                        f"resume at offset={have}",
                        headers={"X-Sharecast-Received": str(have)},
                    )
            t0 = time.perf_counter()

            def start(h: wire.WireHeader) -> StreamIngest | None:
                if not h.sparse:
                    return None  # a version-1 (dense) upload: decoded whole at the end
                return dc.stream_ingest(
                    h, volume_id=volume_id, replace=replace, sharing_nonce=sharing_nonce
                )

            try:
                _h, nbytes, sha, whole, ingest = await _receive_upload(
                    request, dc, volume_id, path, offset, start
                )
            except ClientDisconnect:
                keep = resumable
                log.info("upload of %s: the client disconnected mid-body", volume_id)
                return Response(status_code=400)
            except Interrupted as exc:
                keep = resumable
                if resumable:
                    exc.detail += f"; {exc.received} bytes kept: resume at offset={exc.received}"
                    exc.headers = {"X-Sharecast-Received": str(exc.received)}
                raise
            try:
                if want.hex() != sha:
                    raise Refused(
                        400,
                        f"Content-Digest says sha-256 {want.hex()}, the body "
                        f"has {sha}: corrupted in transit",
                    )
                if resumable and whole != upload_sha256:
                    raise Refused(
                        400,
                        f"the upload's bytes have sha-256 {whole}, not the upload_sha256 "
                        f"{upload_sha256} named: corrupted, or the kept part is of another "
                        "upload",
                    )
                if ingest is not None:
                    sink = ingest
                    info = await dc.uploads.run(lambda: sink.commit(sha256=whole, nbytes=nbytes))
                else:
                    info = await dc.uploads.run(
                        lambda: dc.ingest(
                            path,
                            volume_id=volume_id,
                            sha256=whole,
                            nbytes=nbytes,
                            replace=replace,
                            sharing_nonce=sharing_nonce,
                        )
                    )
            finally:
                if ingest is not None:
                    ingest.abort()  # a no-op after the commit
            log.info(
                "stored %s (share %d, %d bytes) in %.2f s",
                volume_id,
                info.x,
                nbytes,
                time.perf_counter() - t0,
            )
            return info.public()
        finally:
            if not keep and path is not None:
                path.unlink(missing_ok=True)
                if resumable:  # tmp/resume/ goes when it holds no partial upload
                    try:
                        path.parent.rmdir()
                    except OSError:
                        pass
            upload_slots.release()

    @app.get("/v1/uploads/{volume_id}")
    async def upload_state(volume_id: str, request: Request, upload_sha256: str) -> Any:
        """How far an upload got: bytes kept for resuming, and whether it is stored."""
        auth(request, "owner", empty_body=True)
        check_volume_id(volume_id)
        if not _SHA_RE.fullmatch(upload_sha256):
            raise Refused(422, "upload_sha256 must be 64 lower-case hex digits")
        path = dc.store.partial_path(volume_id, upload_sha256)
        stored = volume_id in dc.store and dc.store.info(volume_id).upload_sha256 == upload_sha256
        return {
            "volume_id": volume_id,
            "upload_sha256": upload_sha256,
            "received": path.stat().st_size if path.exists() else 0,
            "stored": stored,
        }

    @app.delete("/v1/uploads/{volume_id}")
    async def drop_uploads(volume_id: str, request: Request) -> Any:
        """Forget every kept partial upload of ``volume_id`` (a publish rolled back)."""
        auth(request, "owner", empty_body=True)
        check_volume_id(volume_id)
        n = dc.store.drop_partials(volume_id)
        return {"volume_id": volume_id, "removed": n}

    @app.post("/v1/volumes/{volume_id}/render")
    async def render(volume_id: str, request: Request) -> Response:
        who = auth(request, "client")
        check_volume_id(volume_id)
        ctype = request.headers.get("content-type", "application/json")
        if ctype.split(";")[0].strip().lower() != "application/json":
            raise Refused(415, f"send the render request as application/json, not {ctype}")
        body = await _read_limited(request, dc.limits.max_json_bytes)
        if hashlib.sha256(body).digest() != who.body_sha256:
            raise Refused(400, "the body does not match its signed Content-Digest")
        try:
            req = RenderRequest.model_validate_json(body)
        except ValidationError as exc:
            malformed, msg = describe_validation(exc)
            raise Refused(400 if malformed else 422, msg) from None
        plan = dc.plan_render(volume_id, req)
        t0 = time.perf_counter()
        with dc.admission.admit(who.key_id, plan.cost):
            done = await _unless_gone(request, dc.renders.run(dc.render_bytes, plan))
        if done is None:
            log.info("render of %s withdrawn: the client went away", volume_id)
            return Response(status_code=499)  # nobody reads it
        data, ms, info = done
        waited = (time.perf_counter() - t0) * 1e3 - ms
        headers = {
            "X-Render-Ms": f"{ms:.3f}",
            "X-Queue-Ms": f"{max(0, waited):.3f}",
            "X-Sharecast-Volume-Digest": info.upload_sha256,
            "X-Sharecast-Datacenter": verifier.datacenter,
        }
        if info.sharing_nonce:
            headers["X-Sharecast-Sharing-Nonce"] = info.sharing_nonce
        return Response(data, media_type=MEDIA_TYPE, headers=headers)

    def openapi() -> dict[str, Any]:
        """FastAPI's schema plus the two request bodies the endpoints read themselves."""
        if app.openapi_schema:
            return app.openapi_schema
        schema = get_openapi(title=app.title, version=app.version, routes=app.routes)
        rr = RenderRequest.model_json_schema(ref_template="#/components/schemas/{model}")
        comps = schema.setdefault("components", {}).setdefault("schemas", {})
        comps.update(rr.pop("$defs", {}))
        comps["RenderRequest"] = rr
        paths = schema["paths"]
        paths["/v1/volumes/{volume_id}/render"]["post"]["requestBody"] = {
            "required": True,
            "content": {
                "application/json": {"schema": {"$ref": "#/components/schemas/RenderRequest"}}
            },
        }
        paths["/v1/volumes/{volume_id}"]["put"]["requestBody"] = {
            "required": True,
            "content": {MEDIA_TYPE: {"schema": {"type": "string", "format": "binary"}}},
        }
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]
    app.add_middleware(SecurityHeaders, hsts=tls)
    return app
