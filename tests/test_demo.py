"""``sharecast demo`` (what ``make demo`` runs) end to end, small: real datacenter processes."""

from __future__ import annotations

from sharecast.cli import main


def test_demo_small(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--phantom-size", "32", "--size", "48", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for scheme in ("mpvr", "msss", "rss"):
        for part in ("plain", "recovered", "side_by_side"):
            assert (out / f"{scheme}_{part}.png").stat().st_size > 0
        assert list(out.glob(f"{scheme}_share_*.png"))
    assert len(list(out.glob("plain_az*_el*.png"))) == 3  # the three conventional views
    assert "SR-MPVR" in text and "SR-RSS" in text
    assert "datacenter 2 is stopped" in text
    # over TLS with per-run keys; ids are random, never the label
    assert "datacenters (TLS, signed requests): dc1=https://127.0.0.1:" in text
    assert "demo-mpvr" not in text
    # the tampering datacenter is named by SR-MPVR and SR-MSSS, detected by SR-RSS
    lines = [
        ln
        for ln in text.splitlines()
        if ln.startswith(("SR-MPVR  named", "SR-MSSS  named", "SR-RSS   named"))
    ]
    assert len(lines) == 3
    assert "named [4]" in lines[0] and "named [4]" in lines[1]
    assert "TAMPERING DETECTED" in lines[2]
