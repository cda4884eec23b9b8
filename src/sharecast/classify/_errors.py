"""The exception tree of :mod:`sharecast.classify`, below :class:`sharecast.SharecastError`::

ClassifyError(SharecastError, ValueError)  arguments or data that cannot be classified
└── TransferFunctionError                  an invalid transfer function (points, JSON)
    └── UnknownPresetError(KeyError)       a preset name that is not one of list_presets()
"""

from __future__ import annotations

from ..errors import SharecastError

__all__ = ["ClassifyError", "TransferFunctionError", "UnknownPresetError"]


class ClassifyError(SharecastError, ValueError):
    """Base of the classification errors: a volume, mapping, light or coefficient that
    cannot be used (empty or non-finite data, an unknown mapping mode, a zero light)."""


class TransferFunctionError(ClassifyError):
    """An invalid transfer function (unsorted points, values out of range, bad JSON)."""


class UnknownPresetError(TransferFunctionError, KeyError):
    """A preset name that is neither a built-in preset nor a ``.json`` file.

    Also a :class:`KeyError` (a failed look-up by name); printed without KeyError's quotes.
    """

    def __str__(self) -> str:
        return Exception.__str__(self)
