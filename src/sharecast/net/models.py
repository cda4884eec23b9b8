"""Request bodies of the datacenter API (pydantic, strict, unknown fields refused).

Render request (``POST /v1/volumes/{id}/render``, JSON)::

    {"camera": {"eye": [x, y, z], "target": [x, y, z], "up": [0, 0, 1],
                "width": 512, "height": 512, "projection": "perspective",
                "fov_y": 30.0, "parallel_scale": 1.0},
     "step": null,              # world units; default the smallest spacing
     "opacity": true,           # include the uint8 opacity (needed once per frame)
     "view_id": "frame-17",     # optional, echoed in the share image header
     "nonce": "9f86d081...",    # optional hex (<= 64 bytes), echoed in the header
     "expect": {"x": 2, "params": {...SchemeParams.to_dict()...}},   # optional
     "options": {...ViewOptions.to_dict()...}}   # optional view-time controls: crop,
                                                 # clip, opacity, jitter, tau, preset

``options`` is parsed by :meth:`sharecast.render.ViewOptions.from_dict` (422 on bad
planes, curves, unknown keys ...); missing keys take the defaults (jitter on).

Every number must be finite (no NaN / Infinity); the camera is further checked by
:class:`sharecast.render.Camera` (degenerate views) and against the datacenter's caps.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..render import Camera

Finite = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = tuple[Finite, Finite, Finite]
_ID = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class CameraModel(_Strict):
    """The wire form of :class:`sharecast.render.Camera`."""

    eye: Vec3
    target: Vec3
    up: Vec3 = (0.0, 0.0, 1.0)
    width: int = Field(ge=1)
    height: int = Field(ge=1)
    projection: Literal["perspective", "parallel"] = "perspective"
    fov_y: Finite = 30.0
    parallel_scale: Finite = 1.0

    def to_camera(self) -> Camera:
        """The camera (raises ValueError for degenerate views, a zero ``up`` included)."""
        if math.hypot(*self.up) < 1e-12:
            raise ValueError("up is zero (or nearly): give a direction, e.g. [0, 0, 1]")
        return Camera(
            self.eye,
            self.target,
            self.up,
            self.width,
            self.height,
            self.projection,
            self.fov_y,
            self.parallel_scale,
        )


class ExpectModel(_Strict):
    """What the client's manifest says this datacenter holds (refused with 409 if not)."""

    x: int | None = Field(default=None, ge=1)
    params: dict[str, int | str] | None = None


class RenderRequest(_Strict):
    camera: CameraModel
    step: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None
    opacity: bool = True
    view_id: Annotated[str, Field(pattern=_ID)] | None = None
    nonce: Annotated[str, Field(pattern=r"^(?:[0-9a-f]{2}){1,64}$")] | None = None
    expect: ExpectModel | None = None
    options: dict[str, Any] | None = None


def describe_validation(exc: ValidationError) -> tuple[bool, str]:
    """``(is_malformed_json, one readable line)`` for a pydantic validation error."""
    errs = exc.errors(include_url=False)
    if any(e.get("type") == "json_invalid" for e in errs):
        e = next(e for e in errs if e.get("type") == "json_invalid")
        return True, f"malformed JSON: {e.get('ctx', {}).get('error', e.get('msg'))}"
    parts = []
    for e in errs[:5]:
        loc = ".".join(str(p) for p in e.get("loc", ())) or "body"
        parts.append(f"{loc}: {e.get('msg')}")
    more = f" (and {len(errs) - 5} more)" if len(errs) > 5 else ""
    return False, "invalid render request: " + "; ".join(parts) + more
