"""Golden outputs of the render kernels (``cases.py``, ``make_golden.py``, ``golden.npz``)."""
