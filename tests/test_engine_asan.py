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
mods = {}
for name, path in (("_core", sys.argv[1]), ("_numeric", sys.argv[2])):
    full = "sharecast.engine." + name
    loader = importlib.machinery.ExtensionFileLoader(full, path)
    spec = importlib.util.spec_from_file_location(full, path, loader=loader)
    mods[name] = importlib.util.module_from_spec(spec)
    loader.exec_module(mods[name])
    sys.modules[full] = mods[name]
import sharecast.engine, sharecast.engine.numeric
assert sharecast.engine._core is mods["_core"], "the sanitized engine was not the one loaded"
assert sys.modules["sharecast.engine._numeric"] is mods["_numeric"]
assert "libasan" in open("/proc/self/maps").read(), "the sanitizer runtime is not loaded"
print("ISA", sharecast.engine.isa())
sys.argv = [sys.argv[3], *sys.argv[4:]]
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


def _isas() -> list[str]:
    from sharecast import engine

    return [i for i in engine.isas() if i in ("base", "avx512")]


def _build() -> tuple[Path, Path]:
    import nanobind

    cmake = _tool("cmake")
    if cmake is None:
        pytest.skip("cmake is not installed (tools/install.py installs it into the venv)")
    gen = ["-G", "Ninja"] if _tool("ninja") else []
    subprocess.run(
        [
            cmake, "-S", str(ROOT), "-B", str(BUILD), *gen,
            "-DSHARECAST_ASAN=ON", "-DCMAKE_BUILD_TYPE=Debug",
            # the portable kernels (every load instrumented) and the AVX-512 lanes if the CPU
            # has them (their masked loads are not instrumented; their indices are the same)
            f"-DSHARECAST_ENGINE_ISAS={';'.join(_isas())}",
            f"-Dnanobind_DIR={nanobind.cmake_dir()}", f"-DPython_EXECUTABLE={sys.executable}",
        ],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    subprocess.run(
        [cmake, "--build", str(BUILD), "--target", "_core", "_numeric", "-j", "2"],
        check=True, capture_output=True, timeout=600,
    )  # fmt: skip
    found = [sorted(BUILD.glob(f"{m}*.so")) for m in ("_core", "_numeric")]
    assert all(found), f"no _core / _numeric extension in {BUILD}"
    return found[0][0], found[1][0]


@pytest.fixture(scope="module")
def asan_build():
    if sys.platform != "linux":
        pytest.skip("the ASan runtime is preloaded on Linux")
    asan, cxxrt = _runtime("libasan.so"), _runtime("libstdc++.so")
    if asan is None or cxxrt is None:
        pytest.skip("the compiler has no AddressSanitizer runtime (libasan)")
    return asan, cxxrt, *_build()


@pytest.mark.slow
@pytest.mark.parametrize("isa", _isas())
def test_fuzzed_cameras_and_geometries_stay_inside_every_array(asan_build, isa):
    asan, cxxrt, core, numeric = asan_build
    env = {
        **os.environ,
        # the sanitizer first; libstdc++ with it, so that its __cxa_throw interceptor finds
        # the real one (the interpreter itself does not link libstdc++)
        "LD_PRELOAD": f"{asan}:{cxxrt}",
        "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=1:halt_on_error=1",
        "SHARECAST_THREADS": "2",
        "SHARECAST_ISA": isa,
        "PYTHONWARNINGS": "ignore",
    }
    n = 100 if isa == "base" else 40
    out = subprocess.run(
        [sys.executable, "-c", _LOAD, str(core), str(numeric), str(FUZZ), str(n), "20261225"],
        env=env, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert "AddressSanitizer" not in out.stderr, out.stderr[-6000:]
    assert out.returncode == 0, out.stderr[-6000:]
    assert f"ISA {isa}" in out.stdout and f"FUZZ DONE {n}" in out.stdout
    lines = dict(line.rsplit(": ", 1) for line in out.stdout.splitlines() if ": " in line)
    rendered = sum(int(v) for k, v in lines.items() if k.startswith("rendered"))
    damaged = sum(int(v) for k, v in lines.items() if k.startswith("damaged"))
    assert rendered >= 3 * n and damaged >= n // 4, out.stdout  # the fuzz reached the kernels
