"""Install sharecast into a virtual environment, building the C++ render engine once.

Used by the Makefile (``make demo``, ``make test``, ``make engine``); standard library only,
so it runs before anything is installed::

    python tools/install.py VENV_PYTHON [--extras test] [--engine-only]

* It checks for a C++ compiler first: without one it prints one line naming what to
  install (``apt-get install g++``) and exits 1, instead of CMake's page of errors.
* It shows the build's progress: pip runs verbosely into ``build/install.log`` and only the
  steps that say where the build is (dependencies, CMake's configure, each compiled
  translation unit ``[i/n]``, the result) reach the terminal. On failure the log's last
  lines are printed and the exit status is pip's.
* ``--engine-only`` rebuilds the engine alone (``--no-deps --no-build-isolation``, into
  the persistent ``build/`` folder): only the changed translation units recompile.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LOG = ROOT / "build" / "install.log"
#: what the build needs in the venv (it runs without build isolation, so ``make engine``
#: can rebuild in place): pyproject's build requirements, and CMake and ninja from PyPI
#: where the system has none recent enough
BUILD_TOOLS = (
    *tomllib.loads((ROOT / "pyproject.toml").read_text())["build-system"]["requires"],
    "ninja>=1.11",
    "cmake>=3.18",
)

#: lines of the verbose pip / scikit-build-core / CMake / ninja output worth showing
_PROGRESS = re.compile(
    r"^\s*(\[\d+/\d+\] |\*\*\* |-- sharecast|-- Build files|Successfully installed|"
    r"ERROR|error:|CMake Error|.*: error: |.*fatal error)"
)

_NO_COMPILER = (
    "sharecast: no C++ compiler found (set CXX, or install one: apt-get install g++ on "
    "Debian/Ubuntu)"
)


def find_compiler(env: dict[str, str] | None = None) -> str | None:
    """The C++ compiler CMake would use: ``$CXX`` if it names an executable, else the
    first of ``c++``, ``g++``, ``clang++`` on ``PATH``; ``None`` if there is none."""
    e = os.environ if env is None else env
    path = e.get("PATH", "")
    cxx = e.get("CXX", "").strip()
    if cxx:
        return shutil.which(cxx.split()[0], path=path)
    for name in ("c++", "g++", "clang++"):
        found = shutil.which(name, path=path)
        if found:
            return found
    return None


def progress_line(line: str) -> str | None:
    """The line to show for one line of the verbose build output, or ``None``."""
    if _PROGRESS.match(line):
        return line.rstrip()
    return None


def _run(cmd: list[str], log: Path) -> int:
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("a", encoding="utf-8") as fh:
        fh.write(f"\n$ {' '.join(cmd)}\n")
        proc = subprocess.Popen(
            cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        assert proc.stdout is not None
        for line in proc.stdout:
            fh.write(line)
            shown = progress_line(line)
            if shown is not None:
                print(f"  {shown}", flush=True)
        return proc.wait()


def _fail(rc: int, log: Path) -> int:
    tail = log.read_text(encoding="utf-8", errors="replace").splitlines()[-40:]
    print("\n".join(tail), file=sys.stderr)
    print(f"sharecast: installation failed (exit {rc}); the whole log is {log}", file=sys.stderr)
    return rc


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("python", help="the virtual environment's python")
    ap.add_argument("--extras", default="test", help="extras to install (default: test)")
    ap.add_argument("--engine-only", action="store_true", help="rebuild the engine only")
    args = ap.parse_args(argv)
    if find_compiler() is None:
        print(_NO_COMPILER, file=sys.stderr)
        return 1
    LOG.parent.mkdir(parents=True, exist_ok=True)
    LOG.write_text("", encoding="utf-8")
    t0 = time.monotonic()
    py = args.python
    pip = [py, "-m", "pip", "install", "--disable-pip-version-check"]
    if args.engine_only:
        print("sharecast: rebuilding the render engine (changed sources only)", flush=True)
        steps = [
            pip + ["-q", *BUILD_TOOLS],
            pip + ["-v", "--no-deps", "--no-build-isolation", "-e", "."],
        ]
    else:
        target = f".[{args.extras}]" if args.extras else "."
        print(
            "sharecast: installing the dependencies and building the render engine "
            f"(C++17; log: {LOG.relative_to(ROOT)})",
            flush=True,
        )
        steps = [
            pip + ["-q", *BUILD_TOOLS],
            pip + ["-v", "--no-build-isolation", "-e", target],
        ]
    for cmd in steps:
        rc = _run(cmd, LOG)
        if rc:
            return _fail(rc, LOG)
    print(f"sharecast: installed in {time.monotonic() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
