"""The exceptions of etde."""

from __future__ import annotations

__all__ = ["JobError", "NumericalError"]



def _key_at(text: str, line: int) -> Optional[str]:
    """The dotted key defined on ``line`` (1-based) of the TOML ``text``."""
    lines = text.splitlines()
    if not 1 <= line <= len(lines):
        return None
    table, counts = "", {}
    for raw in lines[: line - 1]:
        s = raw.strip()
        if s.startswith("[["):
            name = s.strip("[] ")
            counts[name] = counts.get(name, 0) + 1
            table = f"{name}.{counts[name]}"
        elif s.startswith("["):
            table = s.strip("[] ")
    here = lines[line - 1].strip()
    if here.startswith("["):
        return here.strip("[] ")
    key = here.split("=", 1)[0].strip().strip('"')
    if not key:
        return table or None
    return f"{table}.{key}" if table else key


def name_the_key(e: "JobError", text: str) -> "JobError":
    """Fill ``key``, ``value`` and ``expected`` of a parse error from the
    line it points at (the job's text as etde read it)."""
    if e.key is not None:
        return e
    import re

    _AT = re.compile(r"at line (\d+), column (\d+)")
    _UNKNOWN = re.compile(r"unknown field `([^`]+)`, expected (.*)")
    _TYPE = re.compile(r"invalid (?:type|value): (.*?), expected (.*)")
    msg = str(e)
    at = _AT.search(msg)
    key = _key_at(text, int(at.group(1))) if at else None
    unknown, typed = _UNKNOWN.search(msg), _TYPE.search(msg)
    if unknown:
        field = unknown.group(1)
        if key is None or not key.endswith(field):
            key = f"{key}.{field}" if key else field
        e.key, e.value, e.expected = key, field, "a known key: " + unknown.group(2).replace("`", "")
    elif typed:
        e.key, e.value, e.expected = key, typed.group(1), typed.group(2)
    elif key is not None:
        # The value as written on that line; what is wanted: the message's last line.
        line = text.splitlines()[int(at.group(1)) - 1] if at else ""
        value = line.split("=", 1)[1].strip() if "=" in line else None
        last = [m for m in msg.strip().splitlines() if m.strip()][-1].strip()
        e.key, e.value, e.expected = key, value, last
    return e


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
    root that does not bracket, a fixed point that does not converge).

    Where the limit is a size a job key sets, ``key`` names it
    (``"numerics.max_points"``, ``"numerics.max_memory"``), ``needed`` is
    what the run needs and ``limit`` the key's value, in the key's units
    (grid points, bytes); raising the key lets the run go on. Otherwise all
    three are ``None``.
    """

    def __init__(self, message: str, key: Optional[str] = None, needed: Optional[float] = None,
                 limit: Optional[float] = None) -> None:
        super().__init__(message)
        self.key = key
        self.needed = needed
        self.limit = limit
