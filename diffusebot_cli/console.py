"""Terminal output every stage shares: Rich progress bars and status lines, silent when asked.

Progress and status go to stderr so that stdout stays clean for data (``inspect --json``, tables).
Progress bars and step announcements (:func:`step`) are drawn only on a terminal; status lines
(:func:`status`: what was written, the best score) also go to a redirected stderr, so a run logged
to a file keeps its results, and so do the main process's bars, as a plain line at most every
:data:`LINE_INTERVAL_S` seconds (a table run logged for a week shows which cell it is on, and how far).
``--quiet`` silences all of them; errors are always printed.
"""

from __future__ import annotations

import multiprocessing
import sys
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import TypeVar

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

T = TypeVar("T")

_state = {"quiet": False}
# a redirected run's progress line comes at most this often (a run shorter than this prints none)
LINE_INTERVAL_S = 30.0
err_console = Console(stderr=True, highlight=False)
out_console = Console(highlight=False)


def set_quiet(quiet: bool) -> None:
    """Silence progress and status lines for the rest of the process."""
    _state["quiet"] = quiet


def is_quiet() -> bool:
    """True when Rich bars and step announcements are not drawn: under ``--quiet`` or when stderr is
    not a terminal (a redirected run's bars become lines, :class:`_LineBar`)."""
    return _state["quiet"] or not err_console.is_terminal


def status(message: str) -> None:
    """Print one status line (stderr, unwrapped when redirected) unless ``--quiet``."""
    if not _state["quiet"]:
        err_console.print(message, soft_wrap=not err_console.is_terminal)


def step(message: str) -> None:
    """Announce a step in progress (stderr), on a terminal only, like a progress bar: a redirected
    run keeps its results (:func:`status`), not its chatter, and an error stays its only line."""
    if not is_quiet():
        err_console.print(message)


def error(message: str) -> None:
    """Print one error line on stderr, always (plain text: a message is never parsed as markup)."""
    sys.stderr.write(f"error: {' '.join(message.split())}\n")
    sys.stderr.flush()


class _Bar:
    """Handle returned by :func:`progress`: ``advance`` and ``update(description=...)``."""

    def __init__(self, progress: Progress | None, task_id: int | None):
        self._progress, self._task = progress, task_id

    def advance(self, n: float = 1) -> None:
        if self._progress is not None:
            self._progress.advance(self._task, n)

    def update(self, description: str | None = None, **fields: object) -> None:
        if self._progress is not None:
            self._progress.update(self._task, description=description, **fields)


class _LineBar(_Bar):
    """A bar of a run whose stderr is not a terminal. After a step of any open bar, when
    ``LINE_INTERVAL_S`` has passed since the last line, one plain line names every open bar, outermost
    first, with its steps done ("Table 1: EO / hurdling 1/3 > embed-opt hurdling 2/6, 12:01 elapsed");
    the outermost bar adds a last line at its end if it printed one and moved since."""

    def __init__(self, description: str, total: float | None):
        super().__init__(None, None)
        self.description, self.total, self.done = description, total, 0.0
        self.start = self.last = time.monotonic()  # the outermost bar's: the run's clock
        self.printed: float | None = None  # the outermost bar's ``done`` at the last line

    def advance(self, n: float = 1) -> None:
        self.done += n
        outer = _live[0]
        if isinstance(outer, _LineBar) and time.monotonic() - outer.last >= LINE_INTERVAL_S:
            outer.line(" > ".join(bar.state() for bar in _live if isinstance(bar, _LineBar)))

    def update(self, description: str | None = None, **fields: object) -> None:
        if description is not None:
            self.description = description
        if "total" in fields:
            self.total = fields["total"]  # type: ignore[assignment]

    def state(self) -> str:
        return f"{self.description} {self.done:g}" + (f"/{self.total:g}" if self.total is not None else "")

    def line(self, text: str) -> None:
        self.last, self.printed = time.monotonic(), self.done
        minutes, seconds = divmod(int(self.last - self.start), 60)
        status(f"{text}, {minutes}:{seconds:02d} elapsed")

    def close(self) -> None:
        if self.printed is not None and self.printed != self.done:
            self.line(self.state())


_live: list[Progress | _LineBar] = []  # the one Rich live display; nested bars become extra rows of it


@contextmanager
def progress(description: str, total: float | None) -> Iterator[_Bar]:
    """A Rich progress bar (no-op when quiet); a bar opened inside another becomes a row below it.

    Parameters
    ----------
    description : shown left of the bar; ``_Bar.update(description=...)`` changes it (e.g. a live score).
    total : number of steps, or None for an open-ended spinner.
    """
    if _state["quiet"]:
        yield _Bar(None, None)
        return
    if not err_console.is_terminal:
        if multiprocessing.parent_process() is not None:
            # a worker's bars (one sample's co-design, say) would interleave with the run's own lines
            yield _Bar(None, None)
            return
        line_bar = _LineBar(description, total)
        _live.append(line_bar)
        try:
            yield line_bar
        finally:
            _live.pop()
        if not _live:
            line_bar.close()  # not after an error: its line stays the last
        return
    if _live:
        outer = _live[-1]
        task_id = outer.add_task(description, total=total)
        try:
            yield _Bar(outer, task_id)
        finally:
            outer.remove_task(task_id)
        return
    columns = [
        TextColumn("[progress.description]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    ]
    with Progress(*columns, console=err_console, transient=False) as bar:
        _live.append(bar)
        try:
            yield _Bar(bar, bar.add_task(description, total=total))
        finally:
            _live.pop()


def track(items: Iterable[T], description: str, total: int | None = None) -> Iterator[T]:
    """Iterate with a progress bar."""
    if total is None and hasattr(items, "__len__"):
        total = len(items)  # type: ignore[arg-type]
    with progress(description, total) as bar:
        for item in items:
            yield item
            bar.advance()
