"""``sharecast share --profile``: the streamed path's per-stage seconds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sharecast.volume import shepp_logan_phantom


def test_share_profile_prints_the_stages(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sharecast.cli import main

    vol = shepp_logan_phantom(24)
    np.save(tmp_path / "v.npy", vol.data)
    assert main(["share", str(tmp_path / "v.npy"), "-o", str(tmp_path / "o"), "--profile"]) == 0
    err = capsys.readouterr().err
    line = next(ln for ln in err.splitlines() if ln.startswith("profile:"))
    for stage in ("read + classify", "share + encode", "write", "close + fsync", "CPU"):
        assert stage in line
    assert (tmp_path / "o" / "share_5" / "share.bin").is_file()
