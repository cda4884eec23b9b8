"""sharecast: secure cloud volume rendering by secret sharing of pre-classified volumes."""

__version__ = "0.1.0"
