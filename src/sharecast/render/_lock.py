"""One process-wide lock around numba ``parallel=True`` kernels.

Under numba's default *workqueue* threading layer a parallel kernel must not be
entered from two threads at once (DESIGN §2); every caller of a parallel kernel
holds this lock. Render concurrency comes from processes, not threads.
"""

from __future__ import annotations

import threading

KERNEL_LOCK = threading.Lock()
