"""The render engine against golden outputs recorded from the numba engine at commit
7015050 (issue 21, point 3): ``tests/golden/golden.npz``, written by
``tests/golden/make_golden.py``; the cases are defined once in ``tests/golden/cases.py``
through the public render API only.

Every case is re-rendered and compared **bit for bit**, integer and float outputs alike:
same dtype, same shape, same bytes (so −0.0 ≠ 0.0 and a NaN equals only the same NaN).
The classified inputs are checked against the digests recorded with the goldens first,
so that a change of the inputs (classification, a data file) is reported as such and not
as an engine difference. Skips when ``../shared/data`` is absent.
"""

from __future__ import annotations

import json
from functools import cache
from typing import Any

import numpy as np
import pytest
from conftest import data_file
from golden import cases as gc

MAX_BYTES = 3_000_000


@cache
def _golden() -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    with np.load(gc.GOLDEN, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("_meta")))
    return arrays, meta


def _inputs(key: str) -> gc.Inputs:
    inp = gc.load_inputs(key, lambda rel: data_file(*rel.split("/")))
    recorded = _golden()[1]["inputs"][key]
    changed = sorted(k for k, v in inp.digests().items() if recorded.get(k) != v)
    if changed:
        pytest.fail(
            f"data set {key}: the classified inputs changed ({', '.join(changed)}), not "
            "necessarily the engine: the goldens cannot judge it"
        )
    return inp


def _stored(name: str) -> dict[str, np.ndarray]:
    arrays, meta = _golden()
    stored = gc.BY_NAME[name].same_as or name
    return {k: arrays[f"case/{stored}/{k}"] for k in meta["cases"][name]["outputs"]}


def _describe(name: str, got: np.ndarray, want: np.ndarray) -> str:
    """How many values / pixels differ and by how much at most."""
    if got.dtype != want.dtype or got.shape != want.shape:
        return f"{name}: got {got.dtype}{got.shape}, golden {want.dtype}{want.shape}"
    if got.dtype.kind == "f":
        bits = {4: np.uint32, 8: np.uint64}[got.dtype.itemsize]
        diff = got.view(bits) != want.view(bits)
    else:
        diff = got != want
    px = diff.reshape(diff.shape[0] * diff.shape[1], -1).any(axis=1) if diff.ndim >= 2 else diff
    big = np.abs(got.astype(np.float64) - want.astype(np.float64))
    return (
        f"{name}: {int(px.sum())} of {px.size} pixels differ ({int(diff.sum())} values), "
        f"max |difference| {float(np.nanmax(big)) if big.size else 0.0:.6g}"
    )


def test_golden_file_matches_the_cases():
    arrays, meta = _golden()
    assert gc.GOLDEN.stat().st_size <= MAX_BYTES
    assert meta["source_commit"] == "7015050" and meta["image"] == [gc.W, gc.H]
    assert set(meta["cases"]) == set(gc.BY_NAME), "cases.py and golden.npz disagree"
    stored = {k.split("/")[1] for k in arrays if k.startswith("case/")}
    assert stored == {c.name for c in gc.CASES if c.same_as is None}
    for name, m in meta["cases"].items():
        assert m["case"] == gc.BY_NAME[name].to_meta(), f"{name}: its definition changed"
        for out, (dtype, shape) in m["outputs"].items():
            a = _stored(name)[out]
            assert (a.dtype.str, list(a.shape)) == (dtype, shape), f"{name}/{out}"
    assert set(meta["share_sets"]) == set(gc.SHARE_SETS)


def test_golden_cases_are_not_trivial():
    """Every stored image has signal, and no two stored cases are alike: the identity
    test cannot pass on empty or duplicated images. Cases that equal another by design
    say so (``same_as``) and are not stored twice."""
    arrays, meta = _golden()
    seen: dict[bytes, str] = {}
    for c in gc.CASES:
        if c.same_as is not None:
            continue
        out = _stored(c.name)
        img = gc.main_output(out)
        lit = np.count_nonzero(img.reshape(img.shape[0] * img.shape[1], -1).any(axis=1))
        assert lit >= img.shape[0] * img.shape[1] // 5, f"{c.name}: {lit} lit pixels"
        assert np.unique(img).size > 50, f"{c.name}: too few distinct values"
        if "a" in out:
            assert 0.0 < float(out["a"].max()) <= 1.0, c.name
        if "rgb" in out:
            assert out["rgb"].dtype == np.uint8 and out["rgb"].max() > 0, c.name
        key = b"".join(out[k].tobytes() for k in sorted(out))
        assert key not in seen, f"{c.name} is the same as {seen.get(key)}"
        seen[key] = c.name
        # the share images of a scheme case differ from each other
        shares = [out[k].tobytes() for k in out if k[0] == "s" and k[1:].isdigit()]
        assert len(set(shares)) == len(shares), c.name


@pytest.mark.parametrize("name", [c.name for c in gc.CASES])
def test_engine_golden(name: str) -> None:
    case = gc.BY_NAME[name]
    arrays, meta = _golden()
    inp = _inputs(case.data)
    svs = None
    if case.op == "scheme":
        svs = gc.share_volumes(arrays, meta["share_sets"][case.share_set], case.share_set)
    got = gc.compute(case, inp, svs)
    want = _stored(name)
    assert sorted(got) == sorted(want), f"{name}: outputs {sorted(got)}, golden {sorted(want)}"
    bad = []
    for out, w in want.items():
        g = got[out]
        if not (g.dtype == w.dtype and g.shape == w.shape and g.tobytes() == w.tobytes()):
            bad.append(_describe(out, g, w))
    twin = f" (stored as {case.same_as})" if case.same_as else ""
    assert not bad, f"{name}{twin} differs from the golden output:\n  " + "\n  ".join(bad)
