"""Progress reporting shared by every long computation.

Every public ``progress`` argument takes the same three kinds of value:

* ``True`` — a tqdm bar on stderr;
* ``False`` or ``None`` — nothing;
* a callable — called with the number of units finished since the last call.

:func:`check_progress` validates the argument before any work starts (so no bar is
drawn before an input error); :func:`reporter` opens the bar once the work begins.
"""

from __future__ import annotations

import contextlib
import sys
from typing import Any, Callable, Iterator, Union

__all__ = ["Progress", "check_progress", "reporter", "Reporter"]

Progress = Union[bool, None, Callable[[int], Any]]
"""The type of every ``progress`` argument: True, False/None, or a callable of the units done."""


def check_progress(progress: Any) -> Progress:
    """Return ``progress`` if it is True, False, None or a callable; TypeError otherwise."""
    if progress is None or isinstance(progress, bool) or callable(progress):
        return progress
    raise TypeError(
        f"`progress` must be True (a bar on stderr), False or a callable taking the number of units done, "
        f"got {type(progress).__name__}."
    )


class Reporter:
    """What :func:`reporter` yields: ``update(n)`` and ``write(text)`` whatever the kind of progress."""

    def __init__(self, bar: Any = None, callback: Callable[[int], Any] | None = None):
        self._bar = bar
        self._callback = callback

    def update(self, n: int | float) -> None:
        if self._bar is not None:
            self._bar.update(n)
        elif self._callback is not None:
            self._callback(n)

    def write(self, text: str) -> None:
        """A line on stderr above the bar (only when a bar is shown)."""
        if self._bar is not None:
            self._bar.write(text, file=sys.stderr)

    def notice(self, text: str) -> None:
        """A line on stderr whatever the kind of progress (above the bar when one is shown)."""
        if self._bar is not None:
            self._bar.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr, flush=True)

    @property
    def shown(self) -> bool:
        return self._bar is not None


@contextlib.contextmanager
def reporter(progress: Progress, *, total: float, unit: str, desc: str, initial: float = 0) -> Iterator[Reporter]:
    """Open the progress of one computation of ``total`` units (closed on exit, also on errors)."""
    progress = check_progress(progress)
    if progress is True:
        from tqdm import tqdm

        options = {}
        if isinstance(total, float) and not float(total).is_integer() or unit == "t":
            # a continuous quantity (simulated time): no unit prefixes, four digits
            options["bar_format"] = "{desc}: {percentage:3.0f}%|{bar}| " + unit + " = {n:.4g}/{total:.4g} [{elapsed}<{remaining}]"
        bar = tqdm(total=total, initial=initial, unit=unit, unit_scale=total > 10_000, desc=desc, file=sys.stderr,
                   mininterval=0.5, smoothing=0.1, dynamic_ncols=True, leave=False, delay=0.5, **options)
        try:
            yield Reporter(bar=bar)
        finally:
            bar.close()
        return
    if callable(progress):
        if initial:
            progress(initial)
        yield Reporter(callback=progress)
        return
    yield Reporter()
