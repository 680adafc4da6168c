"""What ``context-discovery reproduce`` and the command line show while they
run: messages on stdout, progress bars on stderr (:class:`Console`), scores
in messages and titles (:func:`fmt`), and figures drawn with Ctrl-C held
until each is written (:func:`draw`).
"""

from __future__ import annotations

import gc
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = ["Console", "draw", "fmt"]


class Console:
    """Messages on stdout and progress bars (tqdm) on stderr: messages unless
    ``quiet``, bars only when stderr is a terminal and not ``quiet``."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.progress = (not quiet) and _isatty(sys.stderr)

    def say(self, message: str) -> None:
        if self.quiet:
            return
        if self.progress:
            from tqdm.auto import tqdm

            tqdm.write(message, file=sys.stdout)
        else:
            print(message, flush=True)

    def note(self, message: str) -> None:
        """A progress note on stderr (only on a terminal)."""
        if self.progress:
            from tqdm.auto import tqdm

            tqdm.write(message, file=sys.stderr)

    @contextmanager
    def bar(self, total: int, desc: str, unit: str = "it") -> Iterator[Callable[[int], None]]:
        """A progress bar; yields ``update(n)``."""
        if not self.progress:
            yield _ignore
            return
        from tqdm.auto import tqdm

        with tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr) as bar:
            yield bar.update


def draw(figure: Callable[..., Path], *args: Any, **kwargs: Any) -> Path:
    """``figure(*args, **kwargs)`` with Ctrl-C held until the figure is
    written and its objects are freed, then raised as KeyboardInterrupt.

    Matplotlib's C++ code calls back into Python while it draws: a
    KeyboardInterrupt raised in such a callback comes out as a ValueError
    ("Invalid affine transformation matrix"). A figure is also cyclic garbage
    whose weak-reference callbacks run whenever the collector happens to free
    it; a KeyboardInterrupt raised in one is printed as "Exception ignored"
    and dropped. Hence the collection here, while Ctrl-C is still held.
    Outside the main thread, or when SIGINT is not Python's default handler,
    the call is made as is."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        return figure(*args, **kwargs)
    held: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))
    try:
        path = figure(*args, **kwargs)
        gc.collect()
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if held:
        raise KeyboardInterrupt
    return path


def _ignore(n: int) -> None:
    """The update of a progress bar that is not shown."""


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def fmt(value: float | None, spec: str = ".3f") -> str:
    """A score for a message or title; ``-`` for None."""
    return "-" if value is None else format(value, spec)

