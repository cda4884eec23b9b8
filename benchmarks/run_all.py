"""Run every benchmark in ``benchmarks/`` (``make bench``).

Convention (how a benchmark is discovered): a file ``benchmarks/NAME.py`` whose name does not
start with ``_``, other than this one, that defines a top-level function ``main(argv)`` and
accepts the options of ``_harness.common_parser()`` (``--runs``, ``--warmup``, ``--quick``,
``--json PATH``, ``--data DIR``). Discovery reads the source (:mod:`ast`), it does not import
it. Each benchmark runs in its own Python process (``python benchmarks/NAME.py …``), so one
benchmark's memory, threads and VTK state never touch another's, and a failing benchmark
does not stop the others.

``--json PATH`` collects every benchmark's figures into one file: ``{"NAME": {…}, …}``,
each benchmark writing its own part to a temporary file first. The exit status is 1 when
any benchmark failed.
"""

from __future__ import annotations

import argparse
import ast
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:  # at the end: distributed.py must not shadow the package
    sys.path.append(str(HERE))
from _harness import DEFAULT_DATA  # noqa: E402


def has_main(path: Path) -> bool:
    """True if the module defines a top-level ``def main(...)``."""
    try:
        tree = ast.parse(path.read_text(), filename=str(path))
    except SyntaxError:
        return True  # let it run and fail loudly rather than silently skip it
    return any(isinstance(n, ast.FunctionDef) and n.name == "main" for n in tree.body)


def discover(folder: Path = HERE) -> list[str]:
    """Names of the benchmark modules in ``folder``, sorted."""
    me = Path(__file__).name
    return sorted(
        p.stem
        for p in folder.glob("*.py")
        if not p.name.startswith("_") and p.name != me and has_main(p)
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fast smoke run of every benchmark")
    p.add_argument("--only", nargs="+", metavar="NAME", help="run only these benchmarks")
    p.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    p.add_argument(
        "--json", type=Path, default=None, metavar="PATH", help="write all figures to one JSON file"
    )
    p.add_argument("--data", type=Path, default=DEFAULT_DATA, metavar="DIR")
    p.add_argument("--runs", type=int, default=None, help="timed rounds for every benchmark")
    args = p.parse_args(argv)

    names = discover()
    if args.list:
        print("\n".join(names))
        return 0
    if args.only:
        unknown = sorted(set(args.only) - set(names))
        if unknown:
            print(f"unknown benchmark(s) {unknown}; available: {names}", file=sys.stderr)
            return 2
        names = [n for n in names if n in args.only]

    failed: list[str] = []
    collected: dict[str, object] = {}
    with tempfile.TemporaryDirectory(prefix="sharecast-bench-") as tmp:
        for name in names:
            cmd = [sys.executable, str(HERE / f"{name}.py"), "--data", str(args.data)]
            if args.quick:
                cmd.append("--quick")
            if args.runs is not None:
                cmd += ["--runs", str(args.runs)]
            part = Path(tmp) / f"{name}.json"
            if args.json:
                cmd += ["--json", str(part)]
            print(f"=== {name}: {' '.join(cmd[1:])}", flush=True)
            t0 = time.perf_counter()
            rc = subprocess.call(cmd)
            print(f"=== {name}: exit {rc} after {time.perf_counter() - t0:.1f} s\n", flush=True)
            if rc != 0:
                failed.append(name)
            elif args.json and part.exists():
                collected[name] = json.loads(part.read_text())
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(collected, indent=2) + "\n")
        print(f"figures of {len(collected)} benchmark(s) written to {args.json}")
    if failed:
        print(f"FAILED: {', '.join(failed)}", file=sys.stderr)
        return 1
    print(f"all {len(names)} benchmark(s) ran: {', '.join(names)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
