"""Cold start: how long a datacenter, a cluster of them and a Dask worker take to be useful.

Nothing is compiled at run time (the engine is built at install), so these are process
start, imports, key loading, TLS set-up and the engine's self-test (``warm_kernels``):

* ``datacenter``: one ``sharecast datacenter`` process (real CLI, HTTPS on loopback with a
  throwaway CA, an empty store) from ``Popen`` to ``/v1/health`` answering ``ready``;
  ``--runs`` fresh processes one after another, median and max.
* ``six datacenters``: ``start_datacenters(6)`` as ``sharecast demo`` starts them, all at
  once on this machine's cores, until every one is ready.
* ``dask worker``: a ``distributed.LocalCluster`` with one worker process (one thread, as
  the README deploys them); from the worker's joining (the cluster is up) until it has
  rendered the brick pass of every scheme and the plain renderer
  (``net.dask_backend.warm_brick_kernels``, what a Dask datacenter runs on each worker),
  and from the cluster's creation.

Targets of issue 21: a datacenter ready ≤ 3 s after it starts; a Dask worker renders its
first brick ≤ 5 s after it joins. Run: ``.venv/bin/python benchmarks/cold_start.py``.
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

# benchmarks/distributed.py would shadow the ``distributed`` package: this folder goes last
_HERE = str(Path(__file__).resolve().parent)
sys.path[:] = [d for d in sys.path if str(Path(d or ".").resolve()) != _HERE] + [_HERE]


def datacenter_ready(root: Path, runs: int) -> list[float]:
    from sharecast.net.cluster import ClusterKeys, DatacenterProcess
    from sharecast.net.devca import make_loopback_tls

    keys = ClusterKeys.make(_mkdir(root / "keys"))
    tls = make_loopback_tls(root / "tls")
    out = []
    for r in range(runs):
        dc = DatacenterProcess(1, root / f"dc-run{r}", keys, tls=tls)
        t0 = time.perf_counter()
        dc.start(timeout=120.0)
        out.append(time.perf_counter() - t0)
        dc.stop()
    return out


def six_ready(root: Path) -> float:
    from sharecast.net.cluster import start_datacenters

    t0 = time.perf_counter()
    dcs = start_datacenters(6, root / "six", timeout=300.0)
    dt = time.perf_counter() - t0
    dcs.stop()
    return dt


def dask_first_brick() -> tuple[float, float]:
    from distributed import Client, LocalCluster

    from sharecast.net.dask_backend import warm_brick_kernels

    t0 = time.perf_counter()
    with (
        LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
        ) as c,
        Client(c) as client,
    ):
        client.wait_for_workers(1)
        t1 = time.perf_counter()
        client.submit(warm_brick_kernels, pure=False).result()
        t2 = time.perf_counter()
    return t2 - t1, t2 - t0


def _mkdir(p: Path) -> Path:
    p.mkdir(parents=True, exist_ok=True)
    return p


def main(argv: list[str] | None = None) -> int:
    from _harness import common_parser

    ap = common_parser(__doc__.splitlines()[0])
    ap.add_argument("--no-dask", action="store_true", help="leave out the Dask worker")
    args = ap.parse_args(argv)
    if args.runs is None:  # fresh datacenter processes to time
        args.runs = 2 if args.quick else 5
    res: dict[str, object] = {}
    with tempfile.TemporaryDirectory(prefix="sharecast-cold-") as tmp:
        root = Path(tmp)
        one = datacenter_ready(root, args.runs)
        res["datacenter_ready_s"] = one
        print(
            f"datacenter: ready {statistics.median(one):.2f} s after start (median of "
            f"{len(one)}; max {max(one):.2f} s): "
            f"{'meets' if max(one) <= 3.0 else 'misses'} the target <= 3 s"
        )
        six = six_ready(root)
        res["six_datacenters_ready_s"] = six
        print(f"six datacenters started at once: all ready after {six:.2f} s")
    if not args.no_dask:
        try:
            join, total = dask_first_brick()
        except ImportError as e:  # the [dask] extra
            print(f"dask worker: SKIPPED ({e}; install sharecast[dask])")
        else:
            res["dask_first_brick_after_join_s"] = join
            res["dask_first_brick_after_cluster_start_s"] = total
            print(
                f"dask worker: every scheme's brick pass rendered {join:.2f} s after the "
                f"worker joined ({total:.2f} s after the cluster was created): "
                f"{'meets' if join <= 5.0 else 'misses'} the target <= 5 s"
            )
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
