"""Progress display for long calls (training, certification): a tqdm bar when tqdm is
importable, else plain lines on stderr, at most one a second."""

import sys
import time

try:  # optional (Debian: python3-tqdm)
    from tqdm import tqdm as _tqdm
except ImportError:  # pragma: no cover - depends on the machine
    _tqdm = None


def _duration(seconds):
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return "%d:%02d:%02d" % (h, m, s) if h else "%d:%02d" % (m, s)


class Reporter:
    """Shows `done` of `total` (None: unknown) with a rate, an ETA and named figures.

    mode: True (tqdm if importable, else plain), "tqdm", "plain", or False (silent).
    """

    def __init__(self, desc, total, mode=True, unit="step", file=None, interval=1.0):
        if mode is True:
            mode = "tqdm" if _tqdm is not None else "plain"
        if mode == "tqdm" and _tqdm is None:
            raise ImportError("progress='tqdm' needs the tqdm package (Debian: python3-tqdm)")
        if mode not in (False, None, "tqdm", "plain"):
            raise ValueError("progress must be True, False, 'tqdm' or 'plain', not %r" % (mode,))
        self.mode = mode or None
        self.file = file
        self.interval = interval
        self._bar = None
        self.done = self._printed_done = 0
        self._last_update = None
        self.phase(desc, total, unit)

    def _out(self):
        return self.file if self.file is not None else sys.stderr

    def phase(self, desc, total, unit="step", continued=False):
        """Starts a new count (e.g. certification's regression after its rollouts).
        continued: its clock starts at the previous phase's last update, for a count
        that began before its first report."""
        t0 = self._last_update if continued and self._last_update else time.monotonic()
        self._finish()
        self.desc, self.total, self.unit = desc, total, unit
        self.done = 0
        self._figures = {}
        self._t0 = t0
        self._last_update = None
        self._last_print = None
        self._printed_done = None
        if self.mode == "tqdm":
            self._bar = _tqdm(total=total, desc=desc, unit=unit, file=self.file,
                              dynamic_ncols=True, leave=True)

    def update(self, done, **figures):
        """Sets the count to `done` and the figures shown next to it."""
        if self.mode is None:
            return
        self._last_update = time.monotonic()
        done = max(int(done), 0)
        self._figures = figures
        if self._bar is not None:
            self._bar.set_postfix({k: self._fmt(v) for k, v in figures.items()},
                                  refresh=False)
            if done > self.done:
                self._bar.update(done - self.done)  # refreshes the line
            else:
                self._bar.refresh()
            self.done = done
            return
        self.done = done
        now = time.monotonic()
        final = self.total is not None and done >= self.total and done != self._printed_done
        if final or self._last_print is None or now - self._last_print >= self.interval:
            self._print_line(now)

    @staticmethod
    def _fmt(v):
        if isinstance(v, float):
            return "%.4g" % v
        return str(v)

    def _print_line(self, now):
        elapsed = max(now - self._t0, 1e-9)
        rate = self.done / elapsed
        parts = ["%s: %d" % (self.desc, self.done)]
        if self.total:
            parts[0] += "/%d %ss (%d%%)" % (self.total, self.unit,
                                             100 * self.done // self.total)
        else:
            parts[0] += " %ss" % self.unit
        parts.append("%.0f %ss/s" % (rate, self.unit))
        if self.total and rate > 0 and self.done < self.total:
            parts.append("ETA %s" % _duration((self.total - self.done) / rate))
        else:
            parts.append("elapsed %s" % _duration(elapsed))
        parts.extend("%s %s" % (k, self._fmt(v)) for k, v in self._figures.items())
        print(", ".join(parts), file=self._out(), flush=True)
        self._last_print = now
        self._printed_done = self.done

    def _finish(self):
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.mode == "plain" and self._printed_done != self.done and self.done > 0:
            # the last state (e.g. a stop before the total) is always shown
            self._print_line(time.monotonic())

    def close(self):
        self._finish()
        self.mode = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
