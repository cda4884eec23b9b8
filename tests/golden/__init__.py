"""Golden render outputs (issue 21, point 3): ``cases.py`` defines every case through the
public render API, ``make_golden.py`` records ``golden.npz`` (+ ``golden.json``, its
provenance) from the numba engine of commit 7015050, and ``tests/test_engine_golden.py``
checks the current engine against them bit for bit. Regenerate only for an intended
output change: ``python -m tests.golden.make_golden`` (``--check`` compares only)."""
