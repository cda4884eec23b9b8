"""Section 6 — security (paper 7.1). (Being integrated with sharecast.eval.security.)"""

from __future__ import annotations

from ..context import Context
from ..datasets import Dataset


def steps() -> int:
    return 1


def measure(ctx: Context, ds: Dataset) -> None:
    with ctx.rep.step(f"{ds.name}: security"):
        pass


def figures(ctx: Context) -> None:
    return None


def write(ctx: Context) -> str:
    return "## 6. Security (paper 7.1)\n\n(in progress)\n"
