"""A bounded schema-based fuzz of the datacenter (schemathesis against its OpenAPI schema).

Every operation of ``GET /v1/openapi.json`` gets up to 80 generated requests (about 330 in all),
each **signed** with the right role's key so the generated values reach the validation
behind the signature check; none may answer 5xx. Slow: run with ``-m slow``.
"""

from __future__ import annotations

from collections import Counter

import httpx
import pytest
from _netkit import Creds, ThreadServer, sign

from sharecast.classify import classify
from sharecast.schemes import default_params, share_volume
from sharecast.schemes.files import encode_volume
from sharecast.volume import shepp_logan_phantom

schemathesis = pytest.importorskip("schemathesis")
hypothesis = pytest.importorskip("hypothesis")

PER_OPERATION = 80


@pytest.mark.slow
def test_schema_fuzz_never_5xx(tmp_path):
    from hypothesis import HealthCheck, given, settings

    creds = Creds.make(tmp_path / "keys")
    s = ThreadServer(tmp_path / "dc", creds, "dc-z")
    try:
        rgba = classify(shepp_logan_phantom(16), "colour-coded")
        sv = share_volume(rgba, default_params("mpvr"), volume_id="ph")[0]
        assert s.request("PUT", "/v1/volumes/ph", creds.owner, encode_volume(sv)).status_code == 201
        from hypothesis import strategies as st

        from sharecast.net.wireio import MEDIA_TYPE

        good = encode_volume(sv)
        flipped = bytearray(good)
        flipped[len(good) // 2] ^= 1
        bodies = st.one_of(
            st.binary(max_size=512),
            st.sampled_from([good, good[:100], bytes(flipped), good + b"x"]),
            st.binary(max_size=64).map(lambda b: good[:64] + b),
        )
        schemathesis.openapi.media_type(MEDIA_TYPE, bodies)
        doc = httpx.get(f"{s.url}/v1/openapi.json").json()
        schema = schemathesis.openapi.from_dict(doc)
        counts: Counter[str] = Counter()
        bad: list[str] = []
        with httpx.Client(timeout=60) as http:

            def fuzz(op):
                @settings(
                    max_examples=PER_OPERATION,
                    deadline=None,
                    database=None,
                    suppress_health_check=list(HealthCheck),
                )
                @given(case=op.as_strategy())
                def run(case):
                    kw = case.as_transport_kwargs(base_url=s.url)
                    req = http.build_request(
                        kw["method"],
                        kw["url"],
                        params=kw.get("params"),
                        headers={k: str(v) for k, v in (kw.get("headers") or {}).items()},
                        json=kw.get("json"),
                        content=kw.get("data") if isinstance(kw.get("data"), bytes | str) else None,
                    )
                    body = req.read()
                    path = op.path
                    key = creds.client if path.endswith("/render") else creds.owner
                    if path not in ("/v1/health", "/v1/openapi.json"):
                        h = sign(key, req.method, str(req.url), s.id, body)
                        req.headers.update(h)
                    r = http.send(req)
                    counts[str(r.status_code)] += 1
                    if r.status_code >= 500:
                        bad.append(f"{req.method} {req.url} -> {r.status_code} {r.text[:200]}")

                return run

            for result in schema.get_all_operations():
                fuzz(result.ok())()
        total = sum(counts.values())
        print(f"schema fuzz: {total} requests, {dict(sorted(counts.items()))}")
        assert total >= 3 * PER_OPERATION
        assert counts["401"] < total // 4  # the signed requests got past the signature
        assert not bad, bad[:5]
        assert httpx.get(f"{s.url}/v1/health").json()["status"] in ("ok", "degraded")
    finally:
        s.stop()
