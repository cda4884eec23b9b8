"""Issue 22 point 5: keys and identifiers.

* Key loaders never echo content: key text (PEM) given where a key **path** belongs, in an
  option or ``SHARECAST_CLIENT_KEY`` / ``SHARECAST_OWNER_KEY``, is described, never printed.
* Volume ids are random only: an owner-chosen ``--volume-id`` (a patient name) is refused,
  exit 2, one line that does not repeat it; the human label stays in the signed manifest.
* Key files are reloaded on a content hash, not the mtime: a same-size edit that keeps the
  mtime (a revoked client) is picked up at the next request.
"""

from __future__ import annotations

import os

import pytest

from sharecast.cli import main
from sharecast.net import CLIENT_KEY_ENV, OWNER_KEY_ENV, PrivateKey
from sharecast.net.auth import KeyFile
from sharecast.net.client import resolve_private_key, resolve_public_key
from sharecast.net.errors import ConfigError
from sharecast.net.keys import load_private_key, load_public_keys

PHI = "DOE_JOHN_MRN0012345"


def _secret_lines(pem: str) -> list[str]:
    return [ln for ln in pem.splitlines() if ln and not ln.startswith("-----")]


@pytest.mark.parametrize(("env", "role"), [(CLIENT_KEY_ENV, "client"), (OWNER_KEY_ENV, "owner")])
def test_key_env_holding_pem_text_is_not_echoed(monkeypatch, env, role):
    pem = PrivateKey.generate().pem().decode()
    monkeypatch.setenv(env, pem)
    with pytest.raises(ConfigError) as ei:
        resolve_private_key(None, env, role, "--key")
    msg = str(ei.value)
    assert "key text" in msg and "-----" not in msg, msg
    assert not any(s in msg for s in _secret_lines(pem)), msg


def test_key_loaders_never_echo_key_text(tmp_path):
    pem = PrivateKey.generate().pem().decode()
    secret = _secret_lines(pem)
    f = tmp_path / "owner.key"  # a private key where public keys belong
    f.write_text(pem)
    bare = "".join(secret)  # the base64 without its armour lines
    calls = [
        lambda: load_private_key(pem),
        lambda: load_private_key(bare),
        lambda: load_public_keys(pem),
        lambda: resolve_public_key(pem),
        lambda: load_public_keys(f),
        lambda: KeyFile(f, "client"),
        lambda: KeyFile(pem, "client"),
    ]
    for call in calls:
        with pytest.raises(ConfigError) as ei:
            call()
        msg = str(ei.value)
        assert not any(s in msg for s in secret) and "PRIVATE KEY" not in msg, msg


def test_datacenter_tls_key_holding_pem_text_is_not_echoed(tmp_path, capsys):
    pem = PrivateKey.generate().pem().decode()
    k = PrivateKey.generate("o")
    (tmp_path / "o.pub").write_text(k.public.line() + "\n")
    (tmp_path / "c.pub").write_text(PrivateKey.generate("c").public.line() + "\n")
    args = ["datacenter", "--store", str(tmp_path / "s"), "--id", "dc1"]
    args += ["--owner-key", str(tmp_path / "o.pub"), "--client-keys", str(tmp_path / "c.pub")]
    args += ["--tls-cert", str(tmp_path / "o.pub"), "--tls-key", pem]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--tls-key" in err and not any(s in err for s in _secret_lines(pem)), err


@pytest.mark.parametrize("cmd", ["publish", "share"])
def test_owner_chosen_volume_id_is_refused(tmp_path, capsys, cmd):
    args = [cmd, "--phantom-size", "16", "--volume-id", PHI]
    args += ["--quiet", "--datacenter", "dc1=http://127.0.0.1:9"] if cmd == "publish" else []
    args += ["-o", str(tmp_path / "out")] if cmd == "share" else []
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--volume-id" in err and "--label" in err, err
    assert PHI not in err and not (tmp_path / "out").exists()


def test_random_volume_id_is_accepted_for_replace():
    from sharecast.cli._common import random_volume_id

    vid = random_volume_id(None)
    assert len(vid) == 32 and random_volume_id(vid) == vid != random_volume_id(None)


def test_key_file_same_size_same_mtime_edit_is_reloaded(tmp_path):
    a, b = PrivateKey.generate("a"), PrivateKey.generate("b")
    f = tmp_path / "clients.pub"
    f.write_text(a.public.line() + "\n")
    st = f.stat()
    kf = KeyFile(f, "client")
    assert set(kf.keys()) == {a.id}
    f.write_text(b.public.line() + "\n")  # a revoked, b added: the same size
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))  # and the same mtime
    assert f.stat().st_size == st.st_size and f.stat().st_mtime_ns == st.st_mtime_ns
    assert set(kf.keys()) == {b.id}


def test_publish_shares_with_an_owner_chosen_id_is_refused(tmp_path, capsys, monkeypatch):
    from sharecast.classify import classify
    from sharecast.schemes import default_params, share_volume
    from sharecast.schemes.files import encode_volume
    from sharecast.volume import shepp_logan_phantom

    monkeypatch.setenv(OWNER_KEY_ENV, str(_owner_key_file(tmp_path)))
    rgba = classify(shepp_logan_phantom(16), "colour-coded")
    svs = share_volume(rgba, default_params("mpvr", k=2, n=3), volume_id=PHI)
    for sv in svs:
        (tmp_path / "s" / f"share_{sv.x}").mkdir(parents=True)
        (tmp_path / "s" / f"share_{sv.x}" / "share.bin").write_bytes(encode_volume(sv))
    args = ["publish", "--shares", str(tmp_path / "s"), "--quiet"]
    for i in (1, 2, 3):
        args += ["--datacenter", f"dc{i}=http://127.0.0.1:9"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "owner-chosen volume id" in err and PHI not in err, err


def _owner_key_file(tmp_path):
    from sharecast.net import write_key_pair

    return write_key_pair(PrivateKey.generate("owner"), tmp_path / "keys", "owner")
