"""A one-line progress bar on stderr: cases done, running and failed (only when stderr is a TTY).

"running" is the number of unfinished cases the executor can hold at once (its worker slots), the
most that can be running; a process pool does not report which queued task has started."""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total: int, slots: int, enabled: bool | None = None, reused: int = 0, failed: int = 0,
                 stream=None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.total, self.slots = total, slots
        self.done, self.failed, self.reused = reused, failed, reused
        self.start = time.perf_counter()
        self._draw()

    def finished(self, ok: bool) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        self._draw()

    def _draw(self) -> None:
        if not self.enabled:
            return
        running = min(self.slots, self.total - self.done)
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        bar = "#" * filled + "-" * (width - filled)
        elapsed = time.perf_counter() - self.start
        self.stream.write(f"\r[{bar}] {self.done}/{self.total} done, {running} running, {self.failed} failed"
                          f"{f', {self.reused} reused' if self.reused else ''}  {elapsed:6.1f} s ")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
