"""sharecast: secure cloud volume rendering by secret sharing of pre-classified volumes.

Importing the package is cheap: it loads only the error root. The subpackages
(``sharecast.volume``, ``classify``, ``schemes``, ``render``, ``net``, ...) are imported
where they are used.

Public names: ``SharecastError`` (the root of every exception the package raises on
purpose; the tree is in :mod:`sharecast.errors`), ``IntegrityError`` and ``__version__``.
"""

from .errors import IntegrityError, SharecastError

__version__ = "0.1.0"

__all__ = ["IntegrityError", "SharecastError", "__version__"]
