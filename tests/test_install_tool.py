"""``tools/install.py``: one line naming the compiler to install, and the build's progress."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

TOOL = Path(__file__).resolve().parent.parent / "tools" / "install.py"


def _tool():
    spec = importlib.util.spec_from_file_location("sharecast_install_tool", TOOL)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_missing_compiler_is_one_line_naming_what_to_install(tmp_path):
    out = subprocess.run(
        [sys.executable, str(TOOL), sys.executable],
        env={"PATH": str(tmp_path)},  # an empty folder: no c++, g++ nor clang++
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 1
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "apt-get install g++" in lines[0]
    assert out.stdout == ""


def test_the_compiler_is_found_from_cxx_or_the_path(tmp_path):
    tool = _tool()
    fake = tmp_path / "my-g++"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    assert tool.find_compiler({"PATH": str(tmp_path), "CXX": "my-g++"}) == str(fake)
    assert tool.find_compiler({"PATH": str(tmp_path), "CXX": "absent++"}) is None
    assert tool.find_compiler({"PATH": str(tmp_path)}) is None
    (tmp_path / "g++").write_text("#!/bin/sh\n")
    (tmp_path / "g++").chmod(0o755)
    assert tool.find_compiler({"PATH": str(tmp_path)}) == str(tmp_path / "g++")


def test_progress_shows_the_build_steps_and_hides_pip_noise():
    tool = _tool()
    shown = [
        "[3/8] Building CXX object CMakeFiles/_core.dir/src/sharecast/engine/csrc/loop_fixed.cpp.o",
        "*** Building project with Ninja...",
        "-- sharecast engine: C++ compiler GNU 12.2.0",
        "Successfully installed sharecast-0.1.0",
        "loop.hpp:12:3: error: expected ';'",
    ]
    hidden = [
        "Collecting numpy>=1.26",
        "  Using cached numpy-2.1.0-cp311-cp311-manylinux_2_17_x86_64.whl (16.3 MB)",
        "Requirement already satisfied: pillow>=10.0 in ./.venv/lib/python3.11/site-packages",
        "-- Detecting CXX compile features",
    ]
    assert all(tool.progress_line(s) for s in shown)
    assert not any(tool.progress_line(s) for s in hidden)
