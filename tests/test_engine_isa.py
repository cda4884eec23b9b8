"""Every instruction set the engine holds gives the same bits: the golden images under each.

The kernels are compiled for the baseline and, on x86-64, for AVX2 and AVX-512
(``csrc/isa.hpp``); ``SHARECAST_ISA`` picks one at import. Each set this CPU runs renders
every golden case (``tests/test_engine_golden.py``, recorded from the numba engine of
7015050) in a fresh interpreter; an unknown or unsupported set is refused at import.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sharecast import engine

HERE = Path(__file__).resolve().parent


def test_the_best_set_is_chosen_and_listed():
    assert engine.isas()[0] == "base"
    assert engine.isa() in engine.isas()
    if "SHARECAST_ISA" not in os.environ:
        assert engine.isa() == engine.isas()[-1]


@pytest.mark.parametrize("isa", engine.isas())
def test_golden_images_under_each_instruction_set(isa):
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
         str(HERE / "test_engine_golden.py")],
        env={**os.environ, "SHARECAST_ISA": isa}, cwd=HERE.parent,
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
    assert " passed" in out.stdout and "failed" not in out.stdout


def test_an_unknown_instruction_set_is_refused():
    out = subprocess.run(
        [sys.executable, "-c", "import sharecast.engine"],
        env={**os.environ, "SHARECAST_ISA": "sse9"},
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert out.returncode != 0 and "SHARECAST_ISA=sse9" in out.stderr
    with pytest.raises(ValueError):
        engine.set_isa("sse9")
