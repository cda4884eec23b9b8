"""One process-wide lock around the engine's parallel kernels.

Each render runs one OpenMP team of at most :func:`sharecast.engine.threads` threads
(DESIGN §2). Two renders entered from two Python threads at once would run two teams and
oversubscribe the cores the process was given, so every caller of a parallel kernel holds
this lock. Render concurrency comes from processes, not threads.
"""

from __future__ import annotations

import threading

KERNEL_LOCK = threading.Lock()
