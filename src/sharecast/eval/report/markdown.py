"""Small Markdown writers for the report: tables, figures with captions, numbers."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from ..metrics import ImageQuality, format_psnr


def table(
    headers: Sequence[str], rows: Sequence[Sequence[object]], *, align: str | None = None
) -> str:
    """A GitHub Markdown table; ``align`` one letter per column (l, r, c), default l then r."""
    n = len(headers)
    if align is None:
        align = "l" + "r" * (n - 1)
    if len(align) != n:
        raise ValueError(f"align needs {n} letters, got {align!r}")
    sep = {"l": ":---", "r": "---:", "c": ":---:"}
    out = [
        "| " + " | ".join(str(h) for h in headers) + " |",
        "| " + " | ".join(sep[a] for a in align) + " |",
    ]
    for r in rows:
        if len(r) != n:
            raise ValueError(f"row {r!r} has {len(r)} cells, expected {n}")
        out.append("| " + " | ".join(_cell(c) for c in r) + " |")
    return "\n".join(out)


def _cell(c: object) -> str:
    return str(c).replace("|", "\\|").replace("\n", " ")


def figure(path: Path, root: Path, caption: str, *, number: str) -> str:
    """An embedded PNG (path relative to the report) and its caption below."""
    rel = Path(path).relative_to(root).as_posix()
    return f"![{number}]({rel})\n\n*{number}. {caption}*"


def ms(v: float) -> str:
    """Milliseconds with sensible digits."""
    if v >= 100:
        return f"{v:.0f} ms"
    if v >= 10:
        return f"{v:.1f} ms"
    return f"{v:.2f} ms"


def seconds(v: float) -> str:
    return f"{v:.2f} s" if v < 10 else f"{v:.1f} s"


def pct(v: float, digits: int = 2) -> str:
    return f"{100.0 * v:.{digits}f} %"


def ratio(v: float) -> str:
    if math.isnan(v):
        return "n/a"
    return f"{v:.2f}×"


def times(v: float) -> str:
    """An overhead figure: '11.06×'."""
    return f"{v:.2f}×"


def psnr(q: ImageQuality) -> str:
    """The PSNR of an image comparison: '∞ (identical)' or '41.23 dB'."""
    return format_psnr(q.psnr_db)
