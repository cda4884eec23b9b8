"""``sharecast demo`` (what ``make demo`` runs) end to end, small: real datacenter processes."""

from __future__ import annotations

import re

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
    # every recovery prints its guarantee
    assert "verified: all 5 share images agree; any 2 colluding datacenters" in text
    pixels, _, collude = text.partition("ONE COALITION")
    rows = {
        ln[:26].strip(): ln[27:]
        for ln in pixels.splitlines()
        if ln.startswith(("SR-MPVR 3-of", "SR-MSSS 3-of", "SR-RSS 4-of"))
    }
    # one tamperer (datacenter 4): with n = 5 the coalition-safe default detects it
    for label in ("SR-MPVR 3-of-5", "SR-MSSS 3-of-5"):
        assert rows[label].startswith("detected  named -; TAMPERING DETECTED"), label
    # SR-RSS (3, 4, 5) cannot attribute by residuals, but its random values exceed what share
    # 4 can hold (the wire bounds by share 5's range): that proves datacenter 4 (issue 22)
    # (about 28 % of its random values do; all within the range: p ≈ 0.72^23, named -)
    assert re.match(r"detected  named (-|\[4\]); TAMPERING DETECTED", rows["SR-RSS 4-of-5"])
    # correcting it at n = 5 is a printed assumption; at n = 6 it is corrected by default
    assert rows["SR-MPVR 3-of-5 --correct 1"].startswith("corrected named [4]")
    assert "beyond the coalition-safe radius 0" in rows["SR-MPVR 3-of-5 --correct 1"]
    assert rows["SR-MPVR 3-of-6"].startswith("corrected named [4]; corrected 1 share [4]")
    assert "any 2 colluding datacenters would have been detected" in rows["SR-MPVR 3-of-6"]
    # two colluders (datacenters 2 and 4): detected at n = 5 and n = 6, never corrected
    rows = {
        ln[:26].strip(): ln[27:]
        for ln in collude.splitlines()
        if ln.startswith(("SR-MPVR 3-of", "SR-MSSS 3-of"))
    }
    for label in ("SR-MPVR 3-of-5", "SR-MPVR 3-of-6"):
        assert rows[label].startswith("detected  named -; TAMPERING DETECTED"), label
    # SR-MSSS: the demo coalition's shift makes small shares negative, which proves the
    # colluder that sent them (issue 22): only 2 or 4 may be named
    assert re.match(
        r"detected  named (-|\[[24](, [24])?\]); TAMPERING DETECTED", rows["SR-MSSS 3-of-5"]
    )
    # the old radius, as an assumption, is fooled and blames the honest datacenter 5
    assert rows["SR-MPVR 3-of-5 --correct 1"].startswith("corrected named [5]")
    assert (out / "mpvr_recovered_with_tampering_dc4.png").stat().st_size > 0
