"""``sharecast datacenter --dask local:2`` as a real process, beside two single-node ones.

The owner publishes a (2, 3) SR-MPVR sharing to datacenter 1 (on a Dask LocalCluster of two
worker processes, started by the command) and datacenters 2 and 3 (one process each), over
TLS; the client views in verify mode. Verification cross-checks all three share images
(any wrong one is detected), and the recovered image equals the in-process recovery of an
independent sharing, so the cluster's share image is the exact one.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("distributed")

from sharecast.classify import classify  # noqa: E402
from sharecast.net import Client, publish  # noqa: E402
from sharecast.net.cluster import (  # noqa: E402
    ClusterKeys,
    DatacenterProcess,
    Datacenters,
    make_loopback_tls,
)
from sharecast.render import orbit  # noqa: E402
from sharecast.schemes import default_params, recover, render_share, share_volume  # noqa: E402
from sharecast.volume import shepp_logan_phantom  # noqa: E402


def test_dask_cli_datacenter_serves_verified_frames(tmp_path):
    keys = ClusterKeys.make(tmp_path / "keys")
    tls = make_loopback_tls(tmp_path / "tls")
    env = {"NUMBA_NUM_THREADS": "1"}
    procs = [
        DatacenterProcess(
            i,
            tmp_path / f"dc{i}",
            keys,
            tls=tls,
            extra_args=["--log-level", "warning"] + (["--dask", "local:2"] if i == 1 else []),
            env=env,
        )
        for i in (1, 2, 3)
    ]
    dcs = Datacenters(procs, keys, tls)
    try:
        for p in procs:
            p.launch()
        for p in procs:
            p.wait_ready(240)
        assert procs[0].health()["dask"]["workers"] == 2  # the command started the cluster
        assert "dask" not in procs[1].health()
        rgba = classify(shepp_logan_phantom(32), "colour-coded")
        res = publish(
            rgba, dcs.endpoints, key=dcs.owner_key, ca=dcs.ca, scheme="mpvr", k=2, n=3,
            manifest_path=tmp_path / "m.json", progress=False,
        )  # fmt: skip
        cam = orbit(rgba.alpha.shape, rgba.spacing, rgba.origin, azimuth=30, elevation=15,
                    width=40, height=40)  # fmt: skip
        with Client(res.manifest, key=dcs.client_key, owner_key=dcs.owner_public, ca=dcs.ca) as c:
            v = c.view(cam, mode="verify")
        assert v.verified and v.answered == (1, 2, 3)
        local = share_volume(rgba, default_params("mpvr", k=2, n=3), volume_id="x")
        np.testing.assert_array_equal(v.rgb, recover([render_share(s, cam) for s in local]).rgb)
        log = procs[0].log_path.read_text(errors="replace")
        assert "Traceback" not in log
    finally:
        dcs.stop()
