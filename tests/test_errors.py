"""The one error root: every exception class sharecast defines is a SharecastError.

Walks every module of the package (so a new module or class is covered without editing
this file) and checks the documented trees, the built-in bases callers rely on, and the
exit status the command line gives each kind of error.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import sharecast
from sharecast import IntegrityError, SharecastError

#: The three HTTP-refusal exceptions of ``sharecast.net`` that issue 8 merges into one
#: SharecastError (work of the net/ branch). Empty this set once that lands: the test
#: then holds every exception class of the package to the root.


def _modules() -> list:
    mods = [sharecast]
    for info in pkgutil.walk_packages(sharecast.__path__, "sharecast."):
        if info.name.endswith("__main__"):
            continue
        try:
            mods.append(importlib.import_module(info.name))
        except ModuleNotFoundError as exc:  # an optional third-party package (vtk)
            if (exc.name or "").startswith("sharecast"):
                raise
    return mods


def _exception_classes() -> dict[str, type[BaseException]]:
    found = {}
    for mod in _modules():
        for _, obj in inspect.getmembers(mod, inspect.isclass):
            # warnings (e.g. NonUniformSpacingWarning) are not errors: they are never raised
            if (
                issubclass(obj, BaseException)
                and not issubclass(obj, Warning)
                and obj.__module__ == mod.__name__
            ):
                found[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return found


def test_every_exception_class_is_a_sharecast_error():
    classes = _exception_classes()
    assert len(classes) > 30  # the walk really found the trees
    outside = {name for name, cls in classes.items() if not issubclass(cls, SharecastError)}
    assert not outside, sorted(outside)


def test_public_exceptions_of_each_subpackage_are_sharecast_errors():
    for pkg in ("volume", "classify", "schemes", "wire", "net", "sharing", "field", "render"):
        mod = importlib.import_module(f"sharecast.{pkg}")
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name)
            if (
                inspect.isclass(obj)
                and issubclass(obj, BaseException)
                and not issubclass(obj, Warning)
            ):
                assert issubclass(obj, SharecastError), f"sharecast.{pkg}.{name}"


def test_plain_exception_classes():
    """Not frozen dataclasses: attributes can be set (Starlette and tracebacks do)."""
    for name, cls in _exception_classes().items():
        assert not hasattr(cls, "__dataclass_fields__"), name


def test_trees_and_builtin_bases():
    from sharecast.classify import ClassifyError, TransferFunctionError, UnknownPresetError
    from sharecast.cli import UsageError
    from sharecast.net.errors import ConfigError, CorruptVolume, NetError, NotEnoughShares
    from sharecast.schemes import IncompatibleShares, InsufficientShares, SchemeError
    from sharecast.schemes._params import ParameterError
    from sharecast.volume import (
        MissingMetadataError,
        UnsupportedOptionError,
        VolumeError,
        VolumeFormatError,
    )
    from sharecast.wire import ChecksumMismatch, Truncated, WireFormatError

    tree = {
        VolumeFormatError: VolumeError,
        MissingMetadataError: VolumeFormatError,
        UnsupportedOptionError: VolumeError,
        TransferFunctionError: ClassifyError,
        UnknownPresetError: TransferFunctionError,
        InsufficientShares: SchemeError,
        IncompatibleShares: SchemeError,
        NotEnoughShares: InsufficientShares,
        ConfigError: NetError,
        CorruptVolume: NetError,
        ChecksumMismatch: WireFormatError,
        Truncated: WireFormatError,
    }
    for cls, parent in tree.items():
        assert issubclass(cls, parent), (cls, parent)
    for cls in (
        VolumeError,
        ClassifyError,
        SchemeError,
        ParameterError,
        WireFormatError,
        ConfigError,
        UsageError,
    ):
        assert issubclass(cls, ValueError) and issubclass(cls, SharecastError), cls
    assert issubclass(NetError, RuntimeError)
    assert issubclass(UnknownPresetError, KeyError)
    assert issubclass(UnsupportedOptionError, TypeError)


def test_exit_codes_integrity_3_user_2():
    integrity = {n for n, c in _exception_classes().items() if issubclass(c, IntegrityError)}
    assert {
        "sharecast.wire._errors.ChecksumMismatch",
        "sharecast.net.errors.CorruptVolume",
    } <= integrity
    for name, cls in _exception_classes().items():
        if issubclass(cls, SharecastError):
            assert cls.exit_code == (3 if name in integrity or cls is IntegrityError else 2), name


def test_unknown_preset_message_has_no_keyerror_quotes():
    from sharecast.classify import UnknownPresetError, get_preset

    with pytest.raises(UnknownPresetError) as e:
        get_preset("ct-brain")
    assert str(e.value).startswith("unknown preset 'ct-brain'")
