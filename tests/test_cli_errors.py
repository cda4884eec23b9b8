"""The command line's error contract and its light start-up.

* a :class:`sharecast.SharecastError` or ``OSError`` ends a command with one line on stderr
  and exit status 2 (user error) or 3 (integrity failure); ``--debug`` re-raises it;
* any other exception is a bug: it propagates with its traceback;
* the reader options the error messages name exist and reach the readers;
* ``import sharecast.cli``, ``sharecast --help`` and ``sharecast info`` load none of the
  heavy dependencies (checked through ``sys.modules`` in a fresh interpreter, no timing).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import sharecast.cli._volume_cmds as volume_cmds
from sharecast.classify import TransferFunctionError
from sharecast.cli import build_parser, main
from sharecast.volume import MissingMetadataError

HEAVY = ("sharecast.engine._core", "zarr", "fastapi", "uvicorn", "httpx", "matplotlib")


def _one_line_error(capsys, command: str) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"sharecast {command}: error: ")
    assert "Traceback" not in err
    return lines[0]


def _raw(tmp_path, name="vol.raw", shape=(3, 4, 5), extra=b"") -> str:
    p = tmp_path / name
    p.write_bytes(extra + np.arange(np.prod(shape), dtype=np.uint8).tobytes())
    return str(p)


# -- exit status 2: user errors, one line -----------------------------------------------


def test_os_error_is_one_line_exit_2(tmp_path, capsys):
    assert main(["info", str(tmp_path / "nope.nrrd")]) == 2
    assert "not found" in _one_line_error(capsys, "info")


def test_sharecast_error_is_one_line_exit_2_and_names_the_flags(tmp_path, capsys):
    raw = _raw(tmp_path)
    assert main(["info", raw]) == 2
    line = _one_line_error(capsys, "info")
    assert "--dims NX NY NZ" in line and "--dtype" in line and "dims=" in line


def test_reader_option_for_another_format_is_a_user_error(tmp_path, capsys):
    npy = tmp_path / "v.npy"
    np.save(npy, np.zeros((2, 3, 4), np.uint8))
    assert main(["info", str(npy), "--series-uid", "1.2.3"]) == 2
    assert "--series-uid" in _one_line_error(capsys, "info")


def test_bad_view_and_scheme_options_are_user_errors(tmp_path, capsys):
    png = str(tmp_path / "x.png")
    assert main(["render", "--phantom-size", "16", "--fov", "300", "-o", png]) == 2
    assert "--fov" in _one_line_error(capsys, "render")
    assert main(["render", "--phantom-size", "16", "--background", "mauve", "-o", png]) == 2
    assert "--background" in _one_line_error(capsys, "render")
    out = str(tmp_path / "s")
    assert main(["share", "--phantom-size", "16", "-k", "7", "-n", "5", "-o", out]) == 2
    assert "k=7" in _one_line_error(capsys, "share")
    with pytest.raises(SystemExit) as e:  # argparse: exit 2 with its usage message
        main(["render", "--zoom", "0", "-o", png])
    assert e.value.code == 2


def test_unknown_preset_is_a_user_error(capsys, tmp_path):
    assert main(["share", "--phantom-size", "16", "--preset", "ct-brain", "-o", str(tmp_path)]) == 2
    line = _one_line_error(capsys, "share")
    assert "unknown preset 'ct-brain'" in line and '"' not in line


def test_debug_reraises(tmp_path):
    with pytest.raises(MissingMetadataError):
        main(["--debug", "info", _raw(tmp_path)])


# -- exit status 3: integrity failures --------------------------------------------------


def test_corrupt_share_file_is_an_integrity_failure_exit_3(tmp_path, capsys):
    d = tmp_path / "s"
    assert main(["share", "--phantom-size", "16", "--scheme", "msss", "-o", str(d)]) == 0
    f = d / "share_1" / "share.bin"
    b = bytearray(f.read_bytes())
    b[len(b) // 2] ^= 0x01
    f.write_bytes(bytes(b))
    capsys.readouterr()
    assert main(["render-share", str(d / "share_1"), "--size", "8", "-o", str(tmp_path / "i")]) == 3
    assert "mismatch" in _one_line_error(capsys, "render-share")


# -- bugs keep their traceback ----------------------------------------------------------


@pytest.mark.parametrize("exc", [KeyError("volume_id"), RuntimeError("boom"), ValueError("x")])
def test_a_bug_propagates(monkeypatch, exc):
    def broken(args):
        raise exc

    monkeypatch.setattr(volume_cmds, "cmd_info", broken)
    with pytest.raises(type(exc)):
        main(["info", "--phantom-size", "16"])


def test_a_bug_prints_a_traceback_from_the_console_entry_point(tmp_path):
    code = (
        "import sys, sharecast.cli._volume_cmds as m\n"
        "def broken(args):\n"
        "    return {}['no-such-key']\n"
        "m.cmd_info = broken\n"
        "from sharecast.cli import main\n"
        "sys.exit(main(['info', '--phantom-size', '16']))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1
    assert "Traceback" in r.stderr and "KeyError: 'no-such-key'" in r.stderr
    assert "error:" not in r.stderr


# -- the options the messages name ------------------------------------------------------


def test_header_bytes_and_key_reach_the_readers(tmp_path, capsys):
    raw = _raw(tmp_path, "h_5x4x3_uint8.raw", extra=b"\0" * 7)
    assert main(["info", raw]) == 2
    assert "--header-bytes 7" in _one_line_error(capsys, "info")
    assert main(["info", raw, "--header-bytes", "7"]) == 0
    assert "5 x 4 x 3" in capsys.readouterr().out
    npz = tmp_path / "two.npz"
    np.savez(npz, a=np.zeros((2, 3, 4), np.uint8), b=np.ones((4, 3, 2), np.uint8))
    assert main(["info", str(npz)]) == 2
    assert "--npz-key NAME" in _one_line_error(capsys, "info")
    assert main(["info", str(npz), "--npz-key", "b"]) == 0
    assert "2 x 3 x 4" in capsys.readouterr().out


def test_lesion_range_reaches_classify():
    from sharecast.volume import Volume

    data = np.zeros((16, 16, 16), np.int16)
    data[4:12, 4:12, 4:12] = 100
    vol = Volume(data=data)
    args = build_parser(["render"]).parse_args(
        ["render", "--preset", "colour-coded", "--lesion-range", "50", "150"]
    )
    rgba = volume_cmds.classify_from_args(args, vol, quiet=True)
    assert rgba.alpha[8, 8, 8] > 0 and rgba.alpha[0, 0, 0] == 0
    args = build_parser(["render"]).parse_args(["render", "--preset", "colour-coded"])
    with pytest.raises(TransferFunctionError, match="--lesion-range LO HI"):
        volume_cmds.classify_from_args(args, vol, quiet=True)


# -- light start-up -----------------------------------------------------------------------


def _modules_after(code: str) -> list[str]:
    r = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys, json; print(json.dumps(sorted(sys.modules)))"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def _heavy(mods: list[str]) -> list[str]:
    return sorted({m.split(".")[0] for m in mods} & set(HEAVY))


def test_import_sharecast_cli_is_light():
    mods = _modules_after("import sharecast.cli")
    assert _heavy(mods) == []
    assert "numpy" not in mods  # not even numpy: the parser needs only argparse
    assert _heavy(_modules_after("import sharecast")) == []


def test_help_is_light():
    mods = _modules_after(
        "from sharecast.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass"
    )
    assert _heavy(mods) == []


def test_info_is_light(tmp_path):
    raw = _raw(tmp_path, "small_5x4x3_uint8.raw")
    mods = _modules_after(f"from sharecast.cli import main\nassert main(['info', {raw!r}]) == 0")
    assert _heavy(mods) == []
    assert "PIL" not in {m.split(".")[0] for m in mods}
    mods = _modules_after(
        "from sharecast.cli import main\nassert main(['info', '--phantom-size', '16']) == 0"
    )
    assert _heavy(mods) == []


def test_uncorrected_tampering_exits_3(tmp_path, capsys):
    """``recover`` (like ``view``) exits 3 when tampering is detected and not corrected."""
    import dataclasses

    from sharecast.schemes import files as share_files

    d = tmp_path / "s"
    assert main(["share", "--phantom-size", "16", "--scheme", "rss", "-o", str(d)]) == 0
    imgs = []
    for p in range(1, 6):
        out = tmp_path / f"img_{p}.bin"
        assert main(["render-share", str(d / f"share_{p}"), "--size", "16", "-o", str(out)]) == 0
        imgs.append(str(out))
    im = share_files.read_image(imgs[1])
    values = im.values.copy()
    # an adversary's datacenter, with a valid checksum; by far more than SR-RSS's rounding
    # envelope (0.5 per fixed-point value): a +1 change can hide inside it (~1 run in 10)
    values[values > 0] += 1000
    share_files.write_image(imgs[1], dataclasses.replace(im, values=values))
    capsys.readouterr()
    png = str(tmp_path / "rec.png")
    assert main(["recover", *imgs, "-o", png]) == 3
    captured = capsys.readouterr()
    assert "NOT verified" in captured.err and "Traceback" not in captured.err
