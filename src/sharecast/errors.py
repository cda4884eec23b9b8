"""The root of every exception sharecast raises on purpose.

Everything the package raises because of what it was given (a file, a parameter, a share
image, a datacenter's answer) is a :class:`SharecastError`; anything else (``KeyError``,
``AttributeError``, ...) is a bug and surfaces with its traceback. The trees below the root
live with the code that raises them; many also derive from the built-in exception that
callers used to catch (``ValueError``, ``RuntimeError``, ``KeyError``, ``TypeError``), so
``except ValueError`` keeps working::

    SharecastError                         this module
    ├── IntegrityError                     mixin: data that fails its checksum or its
    │                                      verification (command-line exit status 3)
    ├── volume: VolumeError(ValueError)    sharecast.volume.errors
    │   ├── VolumeFormatError              a file that cannot be read as a volume (and its
    │   │                                  subclasses: UnsupportedFormatError, ...)
    │   └── UnsupportedOptionError(TypeError)  a reader option the format does not take
    ├── classify: ClassifyError(ValueError)     sharecast.classify
    │   └── TransferFunctionError
    │       └── UnknownPresetError(KeyError)
    ├── schemes: SchemeError(ValueError)   sharecast.schemes
    │   ├── InsufficientShares             fewer than k usable share images
    │   └── IncompatibleShares             share images that cannot belong together
    ├── schemes: ParameterError(ValueError)  public scheme parameters that cannot work
    ├── wire: WireFormatError(ValueError)  sharecast.wire (BadMagic, UnsupportedVersion,
    │   │                                  Truncated, BadParameter, TooLarge)
    │   └── ChecksumMismatch(IntegrityError)
    ├── net: NetError(RuntimeError)        sharecast.net.errors (ConfigError, StoreError,
    │   │                                  DatacenterError, AuthError, UploadError,
    │   │                                  NotEnoughShares, ServiceStartError)
    │   └── CorruptVolume(IntegrityError)  a stored chunk that fails its checksum
    └── cli: UsageError(ValueError)        sharecast.cli: options that cannot work together

Each class carries :attr:`SharecastError.exit_code`, the status the ``sharecast`` command
exits with when the error ends a command: 2 for a user error (bad input, options, a refused
request), 3 for an :class:`IntegrityError` (bytes or shares that fail their check).
"""

from __future__ import annotations

__all__ = ["IntegrityError", "SharecastError"]


class SharecastError(Exception):
    """Base of every exception sharecast raises on purpose; the message says what to do."""

    #: Exit status of the ``sharecast`` command when this error ends it (user error).
    exit_code: int = 2


class IntegrityError(SharecastError):
    """Mixin for data that fails its checksum or verification (corrupted or tampered).

    Combine it with the tree the error belongs to, e.g.
    ``class ChecksumMismatch(WireFormatError, IntegrityError)``.
    """

    exit_code = 3
