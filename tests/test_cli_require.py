"""Issue 22 point 7: ``view`` and ``recover`` exit by the guarantee they were required to reach.

``--require verified|corrected|unchecked`` (order verified > corrected > unchecked); the
default is ``verified`` when more than k share images are asked for (``view`` in verify
mode, ``recover`` from more than k files) and ``unchecked`` otherwise (fast mode, exactly k,
``--no-verify``).  Below it: exit 5, one stderr line naming both levels, and no image unless
``--write-anyway`` (then the image and still 5).  Tampering detected stays exit 3.

``view`` runs against real ``sharecast datacenter`` processes on loopback (datacenter 6 a
TEST/DEMO ADVERSARY, ``--tamper shift``); ``recover`` against share image files.
"""

from __future__ import annotations

import dataclasses
import socket
from dataclasses import replace

import pytest

from sharecast.classify import classify
from sharecast.cli import main
from sharecast.net import DatacenterEntry, manifest_for, start_datacenters, upload_shares
from sharecast.schemes import default_params, files, share_volume
from sharecast.volume import shepp_logan_phantom


def _dead_url() -> str:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    return f"http://127.0.0.1:{port}"


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    dcs = start_datacenters(
        6,
        tmp_path_factory.mktemp("dcs"),
        tamper={6: "shift"},
        extra_args=["--log-level", "warning"],
        timeout=180,
    )
    try:
        yield dcs
    finally:
        dcs.stop()


@pytest.fixture(scope="module")
def manifests(cluster, tmp_path_factory):
    """Saved manifests: ``four`` (3, 4) on honest datacenters 1-4; ``down`` the same with
    share 4's datacenter gone (only k = 3 answer); ``six`` (3, 6) with share 4 served by the
    adversary (corrected by the coalition-safe radius 1)."""
    root = tmp_path_factory.mktemp("manifests")
    rgba = classify(shepp_logan_phantom(16), "colour-coded")
    eps = cluster.endpoints

    def publish(k, n, urls, vid):
        shares = share_volume(rgba, default_params("mpvr", k, n), volume_id=vid)
        ups = upload_shares(shares, urls, cluster.owner_key, ca=cluster.ca)
        sv = shares[0]
        return manifest_for(sv, sv.params, sv.volume_id, ups, cluster.owner_key)

    four = publish(3, 4, eps[:4], "req-four")
    dcs = tuple(
        DatacenterEntry(_dead_url() if d.x == 4 else d.url, d.x, d.id, d.volume_sha256)
        for d in four.datacenters
    )
    down = replace(four, datacenters=dcs).sign(cluster.owner_key)
    six = publish(3, 6, [eps[0], eps[1], eps[2], eps[5], eps[4], eps[3]], "req-six")
    return {
        "four": four.save(root / "four.json"),
        "down": down.save(root / "down.json"),
        "six": six.save(root / "six.json"),
    }


def _view(cluster, manifest, out, *extra):
    k = cluster.keys
    return main(
        [
            "view",
            "--manifest",
            str(manifest),
            "--owner-key",
            str(k.owner_pub),
            "--key",
            str(k.client_key_file),
            "--ca",
            str(cluster.ca),
            "--timeout",
            "10",
            "--size",
            "16",
            "-o",
            str(out),
            *extra,
        ]
    )


def test_view_exit_status_follows_require(cluster, manifests, tmp_path, capsys):
    out = tmp_path / "v.png"
    # one datacenter down: verify mode gets only k = 3 -> unchecked, below the default
    assert _view(cluster, manifests["down"], out) == 5
    err = capsys.readouterr().err
    assert "the result is unchecked, below the required verified" in err and not out.exists()
    assert _view(cluster, manifests["down"], out, "--write-anyway") == 5
    assert "written anyway" in capsys.readouterr().err and out.stat().st_size > 100
    out.unlink()
    assert _view(cluster, manifests["down"], out, "--require", "unchecked") == 0
    assert "NOT verified" in capsys.readouterr().err and out.exists()
    out.unlink()
    assert _view(cluster, manifests["down"], out, "--mode", "fast") == 0  # fast: unchecked
    assert out.exists()
    out.unlink()
    assert _view(cluster, manifests["four"], out) == 0  # all 4 agree: verified
    assert "verified: all 4 share images agree" in capsys.readouterr().out and out.exists()
    out.unlink()
    # (3, 6) with one adversary: corrected under the safe radius
    assert _view(cluster, manifests["six"], out) == 5
    err = capsys.readouterr().err
    assert "the result is corrected, below the required verified" in err and not out.exists()
    assert _view(cluster, manifests["six"], out, "--require", "verified") == 5
    assert not out.exists()
    assert _view(cluster, manifests["six"], out, "--require", "corrected") == 0
    assert out.exists()


def test_recover_exit_status_follows_require(tmp_path, capsys):
    d = tmp_path / "s"
    assert main(["share", "--phantom-size", "16", "-n", "6", "-o", str(d)]) == 0
    imgs = []
    for p in range(1, 7):
        out = tmp_path / f"img_{p}.bin"
        assert main(["render-share", str(d / f"share_{p}"), "--size", "12", "-o", str(out)]) == 0
        imgs.append(str(out))
    png = tmp_path / "rec.png"
    capsys.readouterr()
    assert main(["recover", *imgs, "-o", str(png)]) == 0 and png.exists()  # verified
    png.unlink()
    assert main(["recover", *imgs[:3], "-o", str(png)]) == 0 and png.exists()  # k: unchecked
    png.unlink()
    capsys.readouterr()
    assert main(["recover", *imgs[:3], "--require", "verified", "-o", str(png)]) == 5
    assert "unchecked, below the required verified" in capsys.readouterr().err
    assert not png.exists()
    assert main(["recover", *imgs, "--no-verify", "-o", str(png)]) == 0  # checks nothing
    png.unlink()
    im = files.read_image(imgs[1])
    files.write_image(imgs[1], dataclasses.replace(im, values=(im.values + 12345) % im.params.q))
    capsys.readouterr()
    assert main(["recover", *imgs, "-o", str(png)]) == 5  # corrected, below verified
    assert "corrected, below the required verified" in capsys.readouterr().err
    assert not png.exists()
    assert main(["recover", *imgs, "--write-anyway", "-o", str(png)]) == 5 and png.exists()
    png.unlink()
    assert main(["recover", *imgs, "--require", "corrected", "-o", str(png)]) == 0
    assert png.exists()
    png.unlink()
    # tampering detected stays 3, and --write-anyway does not write it
    args = ["recover", *imgs, "--correct", "0", "--write-anyway", "-o", str(png)]
    assert main(args) == 3 and not png.exists()
