"""Each package's ``__all__`` is exactly its documented public API (httpx's
``tests/test_exported_members.py`` is the model).

For every package: the names it defines or re-exports from sharecast (not from typing,
numpy, …) are exactly ``__all__``; every name of ``__all__`` resolves and appears in the
package docstring; nothing private is exported.
"""

from __future__ import annotations

import importlib
import re
import types

import pytest

PACKAGES = [
    "sharecast",
    "sharecast.volume",
    "sharecast.classify",
    "sharecast.field",
    "sharecast.sharing",
    "sharecast.render",
    "sharecast.wire",
    "sharecast.schemes",
    "sharecast.net",
    "sharecast.eval",
    "sharecast.cli",
]
#: dunder names a package may export on purpose
EXPORTED_DUNDERS = {"__version__"}


def _own_public_names(mod: types.ModuleType) -> set[str]:
    """Public names bound in ``mod`` that are defined in the package (its modules) or are
    its own constants; imports from elsewhere (``Any``, ``np``, another sharecast package's
    class used in a signature) do not count."""
    out = set()
    for name, value in vars(mod).items():
        if name.startswith("_") or isinstance(value, types.ModuleType):
            continue
        if name in ("annotations", "TYPE_CHECKING"):
            continue
        origin = getattr(value, "__module__", None)
        if isinstance(origin, str) and not (
            origin == mod.__name__ or origin.startswith(mod.__name__ + ".")
        ):
            continue
        out.add(name)
    return out


@pytest.mark.parametrize("name", PACKAGES)
def test_all_is_exactly_the_public_names(name: str) -> None:
    mod = importlib.import_module(name)
    exported = set(mod.__all__)
    assert len(exported) == len(mod.__all__), f"{name}.__all__ has duplicates"
    for n in exported:
        assert not n.startswith("_") or n in EXPORTED_DUNDERS, f"{name} exports private {n}"
        assert hasattr(mod, n), f"{name}.__all__ names {n}, which does not resolve"
    extra = _own_public_names(mod) - exported
    assert not extra, f"{name} binds public names missing from __all__: {sorted(extra)}"


@pytest.mark.parametrize("name", PACKAGES)
def test_all_is_documented(name: str) -> None:
    mod = importlib.import_module(name)
    doc = mod.__doc__ or ""
    missing = [n for n in mod.__all__ if not re.search(rf"(?<![\w.]){re.escape(n)}\b", doc)]
    assert not missing, f"{name}'s docstring does not document {missing}"


def test_the_walk_can_fail() -> None:
    """The checks above see an undocumented public name (the test is not vacuous)."""
    fake = types.ModuleType("sharecast.fake", "Public API: :func:`a`.")
    fake.__all__ = ["a"]  # type: ignore[attr-defined]

    def a() -> None: ...

    def b() -> None: ...

    a.__module__ = b.__module__ = "sharecast.fake"
    fake.a, fake.b = a, b  # type: ignore[attr-defined]
    assert _own_public_names(fake) - set(fake.__all__) == {"b"}
