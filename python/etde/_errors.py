"""The exceptions of etde."""

from typing import Optional

__all__ = ["JobError", "NumericalError"]


class JobError(ValueError):
    """A job that etde refuses: an unknown key, a value out of range, a
    missing key, TOML that does not parse.

    ``key`` is the dotted job key (``"system.noise_cov"``; ``None`` when the
    job as a whole is wrong), ``value`` the value as given, ``expected`` what
    is allowed, in words.
    """

    def __init__(self, message: str, key: Optional[str] = None, value: Optional[str] = None,
                 expected: Optional[str] = None) -> None:
        super().__init__(message)
        self.key = key
        self.value = value
        self.expected = expected


class NumericalError(RuntimeError):
    """A numerical limit was reached (a grid that cannot hold the density, a
    root that does not bracket, a fixed point that does not converge)."""
