"""A batch's progress: a bar (frames done/total, frames/min, ETA) on a terminal, otherwise one
log record per frame (logger ``qcusd.batch``, level info, with the numbers as JSON fields).
Failures and retries are warnings of the same logger, never overwritten by the bar.

The bar is these few lines rather than tqdm or rich: it needs no more, and neither is a
dependency of qcusd (rich comes only with the test extra).
"""

from __future__ import annotations

import sys
import time as _time

from ..log import fields, get_logger, structured

log = get_logger("batch")


class Progress:
    def __init__(self, total: int, enabled: bool = True, stream=None):
        self.total = total
        self.done = 0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        # JSON log lines on stderr take the place of the bar (a farm's scraper reads every line)
        self.tty = enabled and not structured() and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start = _time.perf_counter()

    def step(self, label: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        elapsed = _time.perf_counter() - self.start
        rate = self.done / elapsed * 60 if elapsed > 0 else 0.0
        eta = (self.total - self.done) * elapsed / self.done
        if self.tty:
            width = 30
            filled = int(width * self.done / self.total)
            bar = "#" * filled + "-" * (width - filled)
            print(f"\r[{bar}] {self.done}/{self.total} {rate:5.1f} frames/min ETA {eta:5.0f}s {label}",
                  end="" if self.done < self.total else "\n", file=self.stream, flush=True)
        else:
            log.info("qcusd: frame %s done (%d/%d, %.1f frames/min, ETA %.0fs)", label, self.done, self.total,
                     rate, eta, extra=fields(event="frame_done", output=label, done=self.done, total=self.total,
                                             frames_per_minute=round(rate, 3), eta_seconds=round(eta, 1)))

    def message(self, text: str, **values) -> None:
        """A warning that must not be overwritten by the bar (failures, retries)."""
        if self.tty and 0 < self.done < self.total:
            print(file=self.stream, flush=True)
        log.warning(text, extra=fields(**values))
