"""Issue 22 point 4: no replay across a datacenter restart (real uvicorn processes on loopback).

The nonce cache lives in memory, so before the fix a captured render request, an owner DELETE
or an upload PUT was accepted again by a datacenter restarted inside the 60 s signature
window. Now a datacenter refuses (401) every request signed before its process started; a
client that signs again (as sharecast clients do for every request, retries included) is
served.
"""

from __future__ import annotations

import httpx
import pytest
from _netkit import sign

from sharecast.net import start_datacenters

VID = "0" * 32


@pytest.fixture(scope="module")
def dc(tmp_path_factory):
    with start_datacenters(1, tmp_path_factory.mktemp("restart"), tls=False) as dcs:
        yield dcs


def _captured(dcs):
    """Three signed requests an eavesdropper (or a log) could keep: render, DELETE, upload."""
    url, dcid = dcs.urls[0], dcs.ids[0]
    render = f"{url}/v1/volumes/{VID}/render"
    body = b'{"camera": {}}'
    delete = f"{url}/v1/volumes/{VID}"
    put = f"{url}/v1/volumes/{VID}?replace=true&offset=0"
    chunk = b"\x00" * 64
    return [
        ("POST", render, body, sign(dcs.client_key, "POST", render, dcid, body)),
        ("DELETE", delete, b"", sign(dcs.owner_key, "DELETE", delete, dcid)),
        ("PUT", put, chunk, sign(dcs.owner_key, "PUT", put, dcid, chunk)),
    ]


def _send(reqs):
    with httpx.Client(timeout=30) as http:
        return [http.request(m, u, content=b, headers=h) for m, u, b, h in reqs]


def test_replay_after_restart_is_refused(dc):
    reqs = _captured(dc)
    first = _send(reqs)
    # accepted by the signature check (then 4xx for the missing volume / bad body, not 401)
    assert all(r.status_code != 401 for r in first), [(r.status_code, r.text) for r in first]
    dc[0].restart(timeout=120)
    again = _send(reqs)  # the same bytes, inside the 60 s window, to the new process
    for r in again:
        assert r.status_code == 401, (r.request.method, r.status_code, r.text)
        assert "before this datacenter started" in r.json()["detail"], r.text
    fresh = _send(_captured(dc))  # signed again after the restart: served as before
    assert [r.status_code for r in fresh] == [r.status_code for r in first]
