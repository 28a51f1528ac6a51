"""Progress for the Python calls: off, a tqdm bar, lines on stderr, or the
caller's own callable (which receives each event as a dict with ``what``,
``done``, ``total``, ``kind`` and ``unit``)."""

from __future__ import annotations

import sys

TYPE_CHECKING = False
if TYPE_CHECKING:
    from typing import Any, Callable, Dict, Optional

    Event = Dict[str, Any]


class _Bars:
    """One tqdm bar (or a stderr line every tenth of the way) for the
    current piece of work; notes always print."""

    def __init__(self) -> None:
        try:
            from tqdm.auto import tqdm
        except ImportError:  # no tqdm: lines on stderr
            tqdm = None
        self._tqdm = tqdm
        self._bar = None
        self._what = None
        self._last = -1

    def __call__(self, e: Event) -> None:
        kind, what, done, total = e["kind"], e["what"], e["done"], e["total"]
        if kind == "note":
            self._write(what)
            return
        if kind == "status":
            return
        label = f"{what} {e['unit']}" if e.get("unit") else what
        if self._tqdm is None:
            step = max((total or 10) // 10, 1)
            if done == total or done // step != self._last:
                self._last = done // step
                print(f"{label}: {done}/{total if total is not None else '?'}", file=sys.stderr)
            return
        if self._bar is None or label != self._what:
            self.close()
            self._bar = self._tqdm(total=total, desc=label, leave=False)
            self._what = label
        if total is not None and self._bar.total != total:
            self._bar.total = total
        self._bar.n = done
        self._bar.refresh()

    def _write(self, line: str) -> None:
        if self._bar is not None and self._tqdm is not None:
            self._tqdm.write(line, file=sys.stderr)
        else:
            print(line, file=sys.stderr)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def sink(progress: Any) -> "tuple[Optional[Callable[[Event], None]], Callable[[], None]]":
    """The callable handed to the engine and what to call when the run ends."""
    if progress is None or progress is False:
        return None, lambda: None
    if progress is True:
        bars = _Bars()
        return bars, bars.close
    if callable(progress):
        return progress, lambda: None
    raise TypeError(f"progress = {progress!r}: give False, True (a bar) or a callable taking an event dict")
