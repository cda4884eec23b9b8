"""View-time controls through real datacenter processes: a crop / clip / opacity / τ change
is one more render request, never an upload; the recovered image equals the in-process
plain render with the same controls; bad controls are refused with 422."""

from __future__ import annotations

import hashlib
import json
import re

import httpx
import numpy as np
import pytest

from sharecast.classify import classify
from sharecast.net import Client, Signer, publish, start_datacenters
from sharecast.net.transport import ssl_context
from sharecast.render import INTERACTIVE_TAU, ClipPlane, ViewOptions, orbit, render
from sharecast.volume import shepp_logan_phantom


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    dcs = start_datacenters(
        3,
        tmp_path_factory.mktemp("dcs"),
        extra_args=["--log-level", "info", "--access-log"],
        timeout=180,
    )
    try:
        yield dcs
    finally:
        dcs.stop()


def _requests(cluster) -> tuple[int, int]:
    """(uploads, render requests) the datacenters logged so far (uvicorn access log)."""
    ups = renders = 0
    for p in cluster:
        text = p.log_path.read_text(errors="replace")
        ups += len(re.findall(r'"PUT /v1/volumes/[^ ]+ HTTP', text))
        renders += len(re.findall(r'"POST /v1/volumes/[^ ]+/render HTTP', text))
    return ups, renders


def _stored(cluster) -> list[tuple[str, str]]:
    """(volume id, upload digest) of every stored share, from the datacenters' own lists."""
    out = []
    signer = Signer(cluster.owner_key)
    with httpx.Client(timeout=30, verify=ssl_context(cluster.ca)) as http:
        for dc, url in zip(cluster.ids, cluster.urls, strict=True):
            target = f"{url}/v1/volumes"
            h = signer.headers("GET", target, dc, hashlib.sha256(b"").digest())
            for v in http.get(target, headers=h).json()["volumes"]:
                out.append((v["volume_id"], v.get("upload_sha256", "")))
    return sorted(out)


@pytest.mark.parametrize("scheme", ["mpvr", "msss"])
def test_view_time_controls_need_no_upload(cluster, tmp_path, scheme):
    rgba = classify(shepp_logan_phantom(32), "colour-coded")
    res = publish(
        rgba,
        cluster.endpoints,
        key=cluster.owner_key,
        ca=cluster.ca,
        scheme=scheme,
        k=2,
        manifest_path=tmp_path / "m.json",
        progress=False,
    )
    p = res.manifest.params
    cam = orbit(rgba.alpha.shape, rgba.spacing, rgba.origin, azimuth=30, elevation=15,
                width=40, height=40)  # fmt: skip
    ups0, renders0 = _requests(cluster)
    stored0 = _stored(cluster)
    assert ups0 >= 3  # the publication itself was uploaded (and logged)
    controls = [
        ViewOptions(),
        ViewOptions(crop=(4.0, 24.0, 2.0, 28.0, 0.0, 31.0)),
        ViewOptions(clip=(ClipPlane((15.5, 15.5, 15.5), (1.0, -0.5, 0.2)),)),
        ViewOptions(opacity_scale=0.4, opacity_curve=((0, 0), (0.2, 0.0), (1, 1))),
        ViewOptions(tau=INTERACTIVE_TAU, jitter=False),
    ]
    seen = []
    with Client(
        tmp_path / "m.json", key=cluster.client_key, owner_key=cluster.owner_public, ca=cluster.ca
    ) as c:
        for opts in controls:
            v = c.view(cam, options=opts)
            plain = render(rgba, cam, tau=p.tau, options=opts)
            assert v.verified
            diff = np.abs(v.rgb.astype(int) - plain.rgb.astype(int))
            assert diff.max() <= (0 if scheme == "msss" else 1)
            np.testing.assert_array_equal(v.alpha, np.floor(plain.alpha * 255 + 0.5) / 255)
            seen.append(plain.rgb)
    # every control changed the image, none uploaded anything
    for img in seen[1:]:
        assert not np.array_equal(img, seen[0])
    ups1, renders1 = _requests(cluster)
    assert ups1 == ups0
    assert renders1 - renders0 >= len(controls) * p.k
    assert _stored(cluster) == stored0


def test_bad_view_options_are_refused_with_422(cluster, tmp_path):
    rgba = classify(shepp_logan_phantom(16), "colour-coded")
    publish(
        rgba,
        cluster.endpoints,
        key=cluster.owner_key,
        ca=cluster.ca,
        scheme="mpvr",
        k=2,
        volume_id="badopts",
        manifest_path=tmp_path / "m.json",
        progress=False,
    )
    cam = orbit(rgba.alpha.shape, width=8, height=8)
    url = f"{cluster.urls[0]}/v1/volumes/badopts/render"
    signer = Signer(cluster.client_key)
    with httpx.Client(timeout=30, verify=ssl_context(cluster.ca)) as http:
        for bad in (
            {"clip": [{"point": [0, 0, 0], "normal": [0, 0, 0]}]},
            {"clip": [[0, 0, 0, 1, 0, 0]] * 7},
            {"opacity_curve": [[0, 0.5], [1, 1]]},
            {"crop": [3, 1, 0, 1, 0, 1]},
            {"tau": 2},
            {"sparkle": True},
        ):
            body = json.dumps({"camera": cam.to_dict(), "options": bad}).encode()
            h = signer.headers("POST", url, cluster.ids[0], hashlib.sha256(body).digest())
            r = http.post(url, content=body, headers={**h, "Content-Type": "application/json"})
            assert r.status_code == 422, (bad, r.status_code, r.text)
            assert "view options" in r.text


def test_several_presets_in_one_publication(cluster, tmp_path):
    """``publish --preset A --preset B`` (what its loop does): one sharing per preset under
    one signed manifest, switched per view by ``ViewOptions.preset`` (no upload on a
    switch); an altered preset list fails the signature."""
    from sharecast.net import ConfigError
    from sharecast.net.manifest import Manifest
    from sharecast.net.owner import merge_presets
    from sharecast.volume import shepp_logan_phantom as phantom

    vol = phantom(24)
    man = tmp_path / "two.manifest.json"
    published = []
    for name, vid in (("colour-coded", "two"), ("ct-bone", "two.ct-bone")):
        r = publish(
            classify(vol, name),
            cluster.endpoints,
            key=cluster.owner_key,
            ca=cluster.ca,
            scheme="mpvr",
            k=2,
            volume_id=vid,
            progress=False,
        )
        published.append((name, r))
    merge_presets(published, key=cluster.owner_key, manifest_path=man)
    m = Manifest.load(man).verify(cluster.owner_public)
    assert m.preset_names == ("colour-coded", "ct-bone")
    assert [ps.volume_id for ps in m.presets] == ["two", "two.ct-bone"]
    cam = orbit(m.shape, m.spacing, m.origin, width=32, height=32, azimuth=30, elevation=15)
    ups0, _ = _requests(cluster)
    images = {}
    with Client(man, key=cluster.client_key, owner_key=cluster.owner_public, ca=cluster.ca) as c:
        for name in ("colour-coded", "ct-bone", ""):
            v = c.view(cam, options=ViewOptions(preset=name))
            plain = render(classify(vol, name or "colour-coded"), cam, tau=m.params.tau)
            assert v.verified
            assert np.abs(v.rgb.astype(int) - plain.rgb.astype(int)).max() <= 1
            images[name] = v.rgb
        with pytest.raises(ConfigError, match="no preset"):
            c.view(cam, options=ViewOptions(preset="ct-lung"))
    assert not np.array_equal(images["colour-coded"], images["ct-bone"])
    np.testing.assert_array_equal(images[""], images["colour-coded"])
    assert _requests(cluster)[0] == ups0
    forged = json.loads(man.read_text())
    forged["manifest"]["presets"][1]["volume_id"] = "two"
    man.write_text(json.dumps(forged))
    with pytest.raises(ConfigError, match="signature"):
        Client(man, key=cluster.client_key, owner_key=cluster.owner_public, ca=cluster.ca)


def test_patient_space_clip_through_the_signed_manifest(cluster, tmp_path, capsys):
    """Issue 25 point 1 through real datacenters: the owner publishes an oblique volume; the
    signed manifest carries its public direction; `sharecast view --clip` in patient space
    (RAS here) equals the plain render with the same patient clip converted locally, and a
    datacenter receives grid-frame options only (the request carries no direction)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from oriented_files import rotation
    from PIL import Image

    from sharecast.cli import main
    from sharecast.net import Manifest
    from sharecast.render.patient import PatientFrame, patient_bounds, patient_options
    from sharecast.volume import Volume

    ph = shepp_logan_phantom(24)
    d = rotation(15.0, -10.0, 20.0)
    vol = Volume(np.asarray(ph.data), ph.spacing, (-12.0, 30.0, 4.0), direction=d.tolist())
    rgba = classify(vol, "ct-bone")
    publish(vol, cluster.endpoints, key=cluster.owner_key, ca=cluster.ca, scheme="msss", k=2,
            manifest_path=tmp_path / "m.json", progress=False)  # fmt: skip
    m = Manifest.load(tmp_path / "m.json")
    np.testing.assert_allclose(m.direction, d, atol=1e-12)
    frame = PatientFrame.of(m.geometry, direction=m.direction)
    lo, hi = patient_bounds(frame)
    cx = float((lo[0] + hi[0]) / 2)
    opts = patient_options(frame, clip=[((cx, 0, 0), (1.0, 0, 0))])  # the patient's left
    assert opts.clip[0].normal != (1.0, 0.0, 0.0)  # converted: the grid frame is oblique
    png = tmp_path / "v.png"
    k = cluster.keys
    argv = ["view", "--manifest", str(tmp_path / "m.json"), "--key", str(k.client_key_file)]
    argv += ["--owner-key", str(k.owner_pub), "--ca", str(cluster.ca)]
    argv += ["--size", "32", f"--clip={-cx},0,0:-1,0,0", "--space", "RAS", "--no-jitter"]
    argv += ["--transparent", "-o", str(png)]
    assert main(argv) == 0, capsys.readouterr().err
    capsys.readouterr()
    got = np.asarray(Image.open(png).convert("RGBA"))
    from sharecast.cli import build_parser
    from sharecast.cli._common import camera_from_args

    args = build_parser().parse_args(argv)
    cam = camera_from_args(args, m.geometry)
    plain = render(rgba, cam, tau=m.params.tau, options=opts.with_(jitter=False))
    np.testing.assert_array_equal(got[..., 3], np.floor(plain.alpha * 255 + 0.5).astype(np.uint8))
    full = render(rgba, cam, tau=m.params.tau, options=ViewOptions(jitter=False))
    assert (full.alpha > 0).sum() > (plain.alpha > 0).sum() > 0
