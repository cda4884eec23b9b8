"""Where the numbers were measured: machine, threads, library versions, commit, load.

One implementation for ``sharecast evaluate`` (the report's header, ``results.json``) and
``benchmarks/`` (their JSON dumps).
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def git_commit(cwd: Path | None = None) -> str | None:
    try:
        r = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=cwd or Path.cwd(),
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() or None


def load_average() -> tuple[float, float, float] | None:
    """1-, 5- and 15-minute load averages (how busy the shared machine was)."""
    try:
        a, b, c = os.getloadavg()
    except OSError:
        return None
    return (round(a, 2), round(b, 2), round(c, 2))


@dataclass(frozen=True)
class Environment:
    """The machine and software one run measured on."""

    cpu: str
    cores: int | None
    engine_threads: int
    engine_build: str
    python: str
    numpy: str
    vtk: str | None
    platform: str
    commit: str | None
    load_at_start: tuple[float, float, float] | None
    time: str


def environment() -> Environment:
    """The environment now (imports the engine and numpy; VTK's version only if installed)."""
    import numpy

    from .. import engine
    from .vtk_reference import vtk_version

    return Environment(
        cpu=cpu_model(),
        cores=os.cpu_count(),
        engine_threads=engine.threads(),
        engine_build=f"{engine.build()}, kernels {engine.isa()}",
        python=sys.version.split()[0],
        numpy=numpy.__version__,
        vtk=vtk_version(),
        platform=platform.platform(),
        commit=git_commit(),
        load_at_start=load_average(),
        time=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    )
