"""TLS with a throwaway CA from ``trustme`` and real uvicorn servers on 127.0.0.1.

An untrusted CA is refused, a certificate for another host name is refused, HSTS is sent
under TLS, the datacenter refuses plain HTTP on a non-loopback address, and the full
publish -> view chain runs over TLS against real datacenter processes.
"""

from __future__ import annotations

import httpx
import numpy as np
import pytest
import trustme
from _netkit import Creds, ThreadServer, sign

from sharecast.classify import classify
from sharecast.net import Client, ConfigError, Limits, NotEnoughShares, publish, start_datacenters
from sharecast.net.devca import LoopbackTLS, make_loopback_tls
from sharecast.net.server import ServerConfig
from sharecast.net.transport import ssl_context
from sharecast.render import orbit, render
from sharecast.volume import shepp_logan_phantom


def _issue(ca: trustme.CA, tmp_path, *names: str) -> LoopbackTLS:
    cert = ca.issue_cert(*names)
    out = LoopbackTLS(tmp_path / "ca.pem", tmp_path / "cert.pem", tmp_path / "key.pem")
    ca.cert_pem.write_to_path(str(out.ca))
    cert.cert_chain_pems[0].write_to_path(str(out.cert))
    cert.private_key_pem.write_to_path(str(out.key))
    return out


@pytest.fixture(scope="module")
def creds(tmp_path_factory):
    return Creds.make(tmp_path_factory.mktemp("keys"))


@pytest.fixture(scope="module")
def tls_server(tmp_path_factory, creds):
    d = tmp_path_factory.mktemp("tls")
    files = _issue(trustme.CA(), d, "127.0.0.1", "localhost")
    s = ThreadServer(d / "store", creds, "dc-t", Limits(), tls=(files.cert, files.key))
    try:
        yield s, files
    finally:
        s.stop()


def test_trusted_ca_works_and_sends_hsts(tls_server, creds):
    s, files = tls_server
    assert s.url.startswith("https://127.0.0.1:")
    url = f"{s.url}/v1/volumes"
    r = httpx.get(url, verify=ssl_context(files.ca), headers=sign(creds.owner, "GET", url, s.id))
    assert r.status_code == 200 and r.json() == {"volumes": []}
    assert r.headers["strict-transport-security"].startswith("max-age=")
    assert r.headers["cache-control"] == "no-store" and "server" not in r.headers
    h = httpx.get(f"{s.url}/v1/health", verify=ssl_context(files.ca)).json()
    assert h["tls"] is True


def test_untrusted_ca_is_refused(tls_server, tmp_path):
    s, _files = tls_server
    other = tmp_path / "other-ca.pem"
    trustme.CA().cert_pem.write_to_path(str(other))
    with pytest.raises(httpx.ConnectError, match="CERTIFICATE_VERIFY_FAILED"):
        httpx.get(f"{s.url}/v1/health", verify=ssl_context(other))
    with pytest.raises(httpx.ConnectError):  # nor trusted by the system store
        httpx.get(f"{s.url}/v1/health", verify=ssl_context(None))


def test_wrong_host_name_is_refused(tmp_path, creds):
    files = _issue(trustme.CA(), tmp_path, "dc.example.org")
    s = ThreadServer(tmp_path / "store", creds, "dc-w", Limits(), tls=(files.cert, files.key))
    try:
        with pytest.raises(httpx.ConnectError, match="match|mismatch|certificate"):
            httpx.get(f"{s.url}/v1/health", verify=ssl_context(files.ca))
    finally:
        s.stop()


def test_server_config_transport_rules(tmp_path, creds):
    common = {
        "store": tmp_path,
        "datacenter_id": "dc1",
        "owner_key": creds.owner_pub,
        "client_keys": creds.clients,
    }
    with pytest.raises(ConfigError, match="refusing to serve plain HTTP on 0.0.0.0"):
        ServerConfig(host="0.0.0.0", **common)
    ServerConfig(host="0.0.0.0", insecure_http=True, **common)
    ServerConfig(host="0.0.0.0", tls_cert=tmp_path / "c", tls_key=tmp_path / "k", **common)
    ServerConfig(host="127.0.0.1", **common)
    with pytest.raises(ConfigError, match="both"):
        ServerConfig(tls_cert=tmp_path / "c", **common)
    with pytest.raises(ConfigError, match="datacenter id"):
        ServerConfig(**{**common, "datacenter_id": "../x"})


def test_devca_certificate_verifies_for_loopback_only(tmp_path):
    import ssl

    files = make_loopback_tls(tmp_path)
    assert (files.key.stat().st_mode & 0o777) == 0o600
    ctx = ssl_context(files.ca)
    assert ctx.verify_mode == ssl.CERT_REQUIRED and ctx.check_hostname


def test_publish_then_view_over_trustme_tls(tmp_path):
    """Three real datacenter processes serving a trustme certificate: the whole chain."""
    files = _issue(trustme.CA(), tmp_path, "127.0.0.1", "localhost")
    rgba = classify(shepp_logan_phantom(24), "colour-coded")
    with start_datacenters(3, tmp_path / "dcs", certs=files, timeout=180) as dcs:
        assert all(u.startswith("https://") for u in dcs.urls)
        res = publish(
            rgba,
            dcs.endpoints,
            key=dcs.owner_key,
            ca=files.ca,
            scheme="mpvr",
            k=2,
            progress=False,
        )
        cam = orbit(rgba.alpha.shape, rgba.spacing, rgba.origin, width=32, height=32)
        with Client(res.manifest, key=dcs.client_key, owner_key=dcs.owner_public, ca=files.ca) as c:
            v = c.view(cam)
        assert v.verified and v.answered == (1, 2, 3)
        with pytest.raises(NotEnoughShares, match="CERTIFICATE_VERIFY_FAILED|TLS"):
            with Client(res.manifest, key=dcs.client_key, owner_key=dcs.owner_public) as c:
                c.view(cam)  # the system trust store does not know this CA
    plain = render(rgba, cam, tau=res.manifest.params.tau)
    assert np.abs(v.rgb.astype(int) - plain.rgb.astype(int)).max() <= 1
