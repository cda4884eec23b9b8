"""Volumes: the :class:`Volume` type, readers for real formats, phantoms."""

from ._types import Volume

__all__ = ["Volume"]
