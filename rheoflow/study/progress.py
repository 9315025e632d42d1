"""The study's progress line on stderr: cases done, running and failed (only when stderr is a TTY),
drawn by the shared :class:`rheoflow.progress.ProgressBar`.

"running" is the number of unfinished cases the executor can hold at once (its worker slots), the
most that can be running; a process pool does not report which queued task has started."""
from __future__ import annotations

from ..progress import ProgressBar


class Progress:
    def __init__(self, total: int, slots: int, enabled: bool | None = None, reused: int = 0, failed: int = 0,
                 stream=None):
        self.bar = ProgressBar(total, label="study", stream=stream, enabled=enabled)
        self.total, self.slots = total, slots
        self.done, self.failed, self.reused = reused, failed, reused
        self._draw()

    def finished(self, ok: bool) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        self._draw()

    def _draw(self) -> None:
        running = min(self.slots, self.total - self.done)
        reused = f", {self.reused} reused" if self.reused else ""
        self.bar.update(self.done, f"{self.done}/{self.total} done, {running} running, {self.failed} failed{reused}",
                        force=True)

    def close(self) -> None:
        self.bar.close()
