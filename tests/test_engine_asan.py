"""The engine never reads or writes outside its arrays: fuzzed inputs under AddressSanitizer.

The engine is built a second time with the build option ``SHARECAST_ASAN=ON``
(``CMakeLists.txt``: ``-fsanitize=address``) into ``build/asan`` (incremental across
runs), loaded in a fresh interpreter in place of the installed ``sharecast.engine._core``
with the sanitizer's runtime preloaded, and driven by ``tests/_engine_fuzz.py``: fuzzed
cameras, geometries and view options through every arithmetic, dense and in bricks, then
the same with one argument of an engine call damaged at random. Any out-of-bounds access
aborts the child with an AddressSanitizer report, which fails the test.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build" / "asan"
FUZZ = Path(__file__).resolve().parent / "_engine_fuzz.py"

_LOAD = r"""
import importlib.machinery, importlib.util, runpy, sys
path = sys.argv[1]
loader = importlib.machinery.ExtensionFileLoader("sharecast.engine._core", path)
spec = importlib.util.spec_from_file_location("sharecast.engine._core", path, loader=loader)
mod = importlib.util.module_from_spec(spec)
loader.exec_module(mod)
sys.modules["sharecast.engine._core"] = mod
import sharecast.engine
assert sharecast.engine._core is mod, "the sanitized engine was not the one loaded"
assert "libasan" in open("/proc/self/maps").read(), "the sanitizer runtime is not loaded"
sys.argv = [sys.argv[2], *sys.argv[3:]]
runpy.run_path(sys.argv[0], run_name="__main__")
"""


def _runtime(lib: str) -> str | None:
    """The compiler's path of ``lib`` (``g++ -print-file-name``), or ``None``."""
    cxx = shutil.which(os.environ.get("CXX", "g++")) or shutil.which("c++")
    if cxx is None:
        return None
    out = subprocess.run([cxx, f"-print-file-name={lib}"], capture_output=True, text=True)
    path = out.stdout.strip()
    return path if out.returncode == 0 and os.path.isabs(path) and os.path.exists(path) else None


def _tool(name: str) -> str | None:
    here = Path(sys.executable).parent / name
    return str(here) if here.exists() else shutil.which(name)


def _build() -> Path:
    import nanobind

    cmake = _tool("cmake")
    if cmake is None:
        pytest.skip("cmake is not installed (tools/install.py installs it into the venv)")
    gen = ["-G", "Ninja"] if _tool("ninja") else []
    subprocess.run(
        [
            cmake, "-S", str(ROOT), "-B", str(BUILD), *gen,
            "-DSHARECAST_ASAN=ON", "-DCMAKE_BUILD_TYPE=Debug",
            f"-Dnanobind_DIR={nanobind.cmake_dir()}", f"-DPython_EXECUTABLE={sys.executable}",
        ],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    subprocess.run(
        [cmake, "--build", str(BUILD), "--target", "_core", "-j", "2"],
        check=True, capture_output=True, timeout=600,
    )  # fmt: skip
    found = sorted(BUILD.glob("_core*.so"))
    assert found, f"no _core extension in {BUILD}"
    return found[0]


@pytest.mark.slow
@pytest.mark.skipif(sys.platform != "linux", reason="the ASan runtime is preloaded on Linux")
def test_fuzzed_cameras_and_geometries_stay_inside_every_array():
    asan, cxxrt = _runtime("libasan.so"), _runtime("libstdc++.so")
    if asan is None or cxxrt is None:
        pytest.skip("the compiler has no AddressSanitizer runtime (libasan)")
    core = _build()
    env = {
        **os.environ,
        # the sanitizer first; libstdc++ with it, so that its __cxa_throw interceptor finds
        # the real one (the interpreter itself does not link libstdc++)
        "LD_PRELOAD": f"{asan}:{cxxrt}",
        "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=1:halt_on_error=1",
        "SHARECAST_THREADS": "2",
        "PYTHONWARNINGS": "ignore",
    }
    out = subprocess.run(
        [sys.executable, "-c", _LOAD, str(core), str(FUZZ), "150", "20261225"],
        env=env, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert "AddressSanitizer" not in out.stderr, out.stderr[-6000:]
    assert out.returncode == 0, out.stderr[-6000:]
    assert "FUZZ DONE 150" in out.stdout
    lines = dict(line.rsplit(": ", 1) for line in out.stdout.splitlines() if ": " in line)
    rendered = sum(int(v) for k, v in lines.items() if k.startswith("rendered"))
    damaged = sum(int(v) for k, v in lines.items() if k.startswith("damaged"))
    assert rendered >= 500 and damaged >= 50, out.stdout  # the fuzz reached the kernels
