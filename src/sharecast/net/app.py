"""The datacenter's HTTP API (FastAPI): :func:`create_app`.

==========================================  =======  ===========================================
endpoint                                    token    answer
==========================================  =======  ===========================================
``GET /v1/health``                          none     ``{"status": "ok", "ready": ..., ...}``
``GET /v1/volumes``                         owner    ``{"volumes": [info, ...]}``
``GET /v1/volumes/{id}``                    owner    info (id, share x, scheme parameters, ...)
``PUT /v1/volumes/{id}[?replace=true]``     owner    201 + info; body: a share volume in the
                                                     wire format, streamed to disk, optional
                                                     ``Content-Digest: sha-256=:<b64>:``
``DELETE /v1/volumes/{id}``                 owner    info of the deleted volume
``POST /v1/volumes/{id}/render``            client   the share image in the wire format
                                                     (``application/vnd.sharecast.share``), with
                                                     ``X-Render-Ms`` / ``X-Queue-Ms``; body: a
                                                     JSON :class:`~.models.RenderRequest`
==========================================  =======  ===========================================

Every refusal is a 4xx (5xx only for the server's own faults) with ``{"detail": "..."}``
saying what was wrong: 400 malformed body / JSON / checksum, 401 / 403 token, 404 unknown
volume, 409 exists or does not match the manifest, 413 over a cap, 415 wrong content
type, 422 invalid values (camera, parameters, ids), 503 render queue full (``Retry-After``).

Uploads are checked from their header before the body is read (kind, volume id, scheme
parameters, geometry, size caps), written to the store's ``tmp/`` while their SHA-256 is
computed, decoded (BLAKE2b trailer verified) and only then committed; a failed or interrupted
upload leaves nothing visible.
"""

from __future__ import annotations

import asyncio
import base64
import hashlib
import logging
import time
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from pydantic import ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from .. import wire
from .auth import AuthFailure, Role, Tokens, authorize
from .errors import CorruptVolume, InvalidVolumeId, StoreError, VolumeExists, VolumeNotFound
from .models import RenderRequest, describe_validation
from .pool import Busy
from .service import Datacenter, RequestError
from .store import check_volume_id
from .wireio import MEDIA_TYPE

log = logging.getLogger("sharecast.datacenter")
WRITE_BATCH = 4 << 20


def _detail(status: int, detail: str, headers: dict | None = None) -> JSONResponse:
    return JSONResponse({"detail": detail}, status_code=status, headers=headers)


def _content_digest(value: str | None) -> bytes | None:
    """The SHA-256 of an RFC 9530 ``Content-Digest`` header (other algorithms ignored)."""
    if value is None:
        return None
    for item in value.split(","):
        alg, _, rest = item.strip().partition("=")
        if alg.strip().lower() != "sha-256":
            continue
        rest = rest.strip()
        try:
            if not (rest.startswith(":") and rest.endswith(":")):
                raise ValueError("not an RFC 8941 byte sequence")
            raw = base64.b64decode(rest[1:-1], validate=True)
            if len(raw) != 32:
                raise ValueError(f"{len(raw)} bytes, expected 32")
        except ValueError as exc:
            raise RequestError(
                400,
                f"malformed Content-Digest sha-256 ({exc}); send "
                "'Content-Digest: sha-256=:<base64>:'",
            ) from None
        return raw
    return None


def _write_batch(f, parts: list[bytes], digest) -> None:
    for part in parts:
        f.write(part)
        digest.update(part)


async def _receive_upload(
    request: Request, dc: Datacenter, volume_id: str, path: Path
) -> tuple[wire.WireHeader, int, str]:
    """Stream an upload body to ``path``; ``(header, bytes, sha256 hex)``. Refuses early."""
    cap = dc.limits.max_upload_bytes
    declared = request.headers.get("content-length")
    if declared is not None:
        if not declared.isdigit():
            raise RequestError(400, f"malformed Content-Length {declared!r}")
        if int(declared) > cap:
            raise RequestError(
                413, f"upload of {int(declared)} bytes is over this datacenter's cap of {cap} bytes"
            )
    head: bytearray | None = bytearray()
    header: wire.WireHeader | None = None
    total = 0
    digest = hashlib.sha256()
    batch: list[bytes] = []
    batch_len = 0
    with open(path, "wb") as f:
        async for chunk in request.stream():
            if not chunk:
                continue
            total += len(chunk)
            if header is None:
                head += chunk
                try:
                    header = wire.peek_header(bytes(head), max_total_size=cap)
                except wire.Truncated:
                    if len(head) <= wire.MAX_HEADER_SIZE:
                        continue
                    raise RequestError(400, "share volume header does not parse") from None
                except wire.TooLarge as exc:
                    raise RequestError(413, f"share volume too large: {exc}") from None
                except wire.WireFormatError as exc:
                    status = 422 if isinstance(exc, wire.BadParameter) else 400
                    raise RequestError(status, f"invalid share volume header: {exc}") from None
                dc.check_upload_header(header, volume_id)
                if declared is not None and int(declared) != header.total_size:
                    raise RequestError(
                        400,
                        f"Content-Length is {declared} but the share "
                        f"volume's header declares {header.total_size} bytes",
                    )
                chunk, head = bytes(head), None
            if total > header.total_size:
                raise RequestError(
                    400, f"body is longer than the {header.total_size} bytes its header declares"
                )
            batch.append(chunk)
            batch_len += len(chunk)
            if batch_len >= WRITE_BATCH:
                await asyncio.to_thread(_write_batch, f, batch, digest)
                batch, batch_len = [], 0
        await asyncio.to_thread(_write_batch, f, batch, digest)
    if header is None:
        raise RequestError(400, f"body of {total} bytes ends inside the share volume header")
    if total < header.total_size:
        raise RequestError(
            400,
            f"body ended after {total} of the {header.total_size} bytes "
            "its header declares (interrupted upload?)",
        )
    return header, total, digest.hexdigest()


async def _read_limited(request: Request, cap: int) -> bytes:
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > cap:
        raise RequestError(413, f"request body of {declared} bytes is over the {cap}-byte cap")
    out = bytearray()
    async for chunk in request.stream():
        out += chunk
        if len(out) > cap:
            raise RequestError(413, f"request body is over the {cap}-byte cap")
    return bytes(out)


def create_app(
    dc: Datacenter,
    tokens: Tokens,
    *,
    warm_up: bool = True,
    preload: bool = False,
    close_on_shutdown: bool = True,
) -> FastAPI:
    """The FastAPI app serving ``dc``; startup warms the kernels (and preloads volumes)."""

    @asynccontextmanager
    async def lifespan(_app: FastAPI):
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
        openapi_url=None,
    )
    upload_slots = asyncio.Semaphore(dc.limits.max_pending_uploads)

    def auth(request: Request, role: Role) -> None:
        authorize(request.headers.get("authorization"), tokens, role)

    # -- error mapping ------------------------------------------------------------------

    @app.exception_handler(AuthFailure)
    async def _auth_failed(_r, exc: AuthFailure):
        hdr = {"WWW-Authenticate": "Bearer"} if exc.status == 401 else None
        return _detail(exc.status, exc.detail, hdr)

    @app.exception_handler(RequestError)
    async def _refused(_r, exc: RequestError):
        return _detail(exc.status, exc.detail)

    @app.exception_handler(Busy)
    async def _busy(_r, exc: Busy):
        return _detail(503, exc.detail, {"Retry-After": str(max(1, round(exc.retry_after)))})

    @app.exception_handler(StoreError)
    async def _store(_r, exc: StoreError):
        status = {VolumeNotFound: 404, VolumeExists: 409, InvalidVolumeId: 422}.get(type(exc), 500)
        if isinstance(exc, CorruptVolume):
            log.error("%s", exc)
        return _detail(status, str(exc))

    @app.exception_handler(RequestValidationError)
    async def _invalid(_r, exc: RequestValidationError):
        parts = [
            f"{'.'.join(str(p) for p in e.get('loc', ()))}: {e.get('msg')}"
            for e in exc.errors()[:5]
        ]
        return _detail(422, "invalid request: " + "; ".join(parts))

    @app.exception_handler(StarletteHTTPException)
    async def _http(_r, exc: StarletteHTTPException):
        return _detail(exc.status_code, str(exc.detail), getattr(exc, "headers", None))

    @app.exception_handler(Exception)
    async def _crash(_r, exc: Exception):
        log.exception("internal error")
        return _detail(500, f"internal error: {type(exc).__name__}: {exc}")

    # -- endpoints ----------------------------------------------------------------------

    @app.get("/v1/health")
    async def health():
        return dc.health()

    @app.get("/v1/volumes")
    async def list_volumes(request: Request):
        auth(request, "owner")
        return {"volumes": [i.public() for i in dc.store.infos()]}

    @app.get("/v1/volumes/{volume_id}")
    async def get_volume(volume_id: str, request: Request):
        auth(request, "owner")
        return dc.store.info(check_volume_id(volume_id)).public()

    @app.delete("/v1/volumes/{volume_id}")
    async def delete_volume(volume_id: str, request: Request):
        auth(request, "owner")
        info = await asyncio.to_thread(dc.delete, check_volume_id(volume_id))
        return info.public()

    @app.put("/v1/volumes/{volume_id}", status_code=201)
    async def upload(volume_id: str, request: Request, replace: bool = False):
        auth(request, "owner")
        check_volume_id(volume_id)
        if volume_id in dc.store and not replace:
            raise VolumeExists(
                f"volume {volume_id!r} is already stored; delete it first or "
                "upload with ?replace=true"
            )
        want = _content_digest(request.headers.get("content-digest"))
        try:
            await asyncio.wait_for(upload_slots.acquire(), dc.limits.queue_wait_s)
        except TimeoutError:
            raise Busy("another upload is in progress; try again later") from None
        path = dc.store.temp_path(".upload")
        try:
            t0 = time.perf_counter()
            _h, nbytes, sha = await _receive_upload(request, dc, volume_id, path)
            if want is not None and want.hex() != sha:
                raise RequestError(
                    400,
                    f"Content-Digest says sha-256 {want.hex()}, the body "
                    f"has {sha}: corrupted in transit",
                )
            info = await dc.uploads.run(
                lambda: dc.ingest(
                    path, volume_id=volume_id, sha256=sha, nbytes=nbytes, replace=replace
                )
            )
            log.info(
                "stored %s (share %d, %d bytes) in %.2f s",
                volume_id,
                info.x,
                nbytes,
                time.perf_counter() - t0,
            )
            return info.public()
        finally:
            path.unlink(missing_ok=True)
            upload_slots.release()

    @app.post("/v1/volumes/{volume_id}/render")
    async def render(volume_id: str, request: Request):
        auth(request, "client")
        check_volume_id(volume_id)
        ctype = request.headers.get("content-type", "application/json")
        if ctype.split(";")[0].strip().lower() != "application/json":
            raise RequestError(415, f"send the render request as application/json, not {ctype}")
        body = await _read_limited(request, dc.limits.max_json_bytes)
        try:
            req = RenderRequest.model_validate_json(body)
        except ValidationError as exc:
            malformed, msg = describe_validation(exc)
            raise RequestError(400 if malformed else 422, msg) from None
        plan = dc.plan_render(volume_id, req)
        t0 = time.perf_counter()
        data, ms = await dc.renders.run(dc.render_bytes, plan)
        waited = (time.perf_counter() - t0) * 1e3 - ms
        return Response(
            data,
            media_type=MEDIA_TYPE,
            headers={"X-Render-Ms": f"{ms:.3f}", "X-Queue-Ms": f"{max(0, waited):.3f}"},
        )

    return app
