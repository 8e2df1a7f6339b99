"""Observation and action spaces: gymnasium.spaces.Box when gymnasium is importable, else
a small Box with the same basic interface (shape, low, high, dtype, sample, contains)."""

import numpy as np

try:  # optional: the package needs only numpy
    from gymnasium.spaces import Box as _GymBox
except ImportError:  # pragma: no cover - depends on the machine
    _GymBox = None


class Box:
    """A box in R^n: low <= x <= high element-wise (bounds may be infinite)."""

    def __init__(self, low, high, shape, dtype=np.float32, seed=None):
        self.shape = tuple(shape)
        self.dtype = np.dtype(dtype)
        self.low = np.broadcast_to(np.asarray(low, self.dtype), self.shape).copy()
        self.high = np.broadcast_to(np.asarray(high, self.dtype), self.shape).copy()
        self.np_random = np.random.default_rng(seed)

    def seed(self, seed=None):
        self.np_random = np.random.default_rng(seed)
        return [seed]

    def sample(self):
        """Uniform over bounded dimensions; like gymnasium, a normal draw (shifted to the
        finite bound, if any) where a bound is infinite."""
        lo, hi = self.low.astype(np.float64), self.high.astype(np.float64)
        out = np.empty(self.shape)
        bounded = np.isfinite(lo) & np.isfinite(hi)
        out[bounded] = self.np_random.uniform(lo[bounded], hi[bounded])
        below = np.isfinite(lo) & ~np.isfinite(hi)
        above = ~np.isfinite(lo) & np.isfinite(hi)
        free = ~np.isfinite(lo) & ~np.isfinite(hi)
        out[below] = lo[below] + self.np_random.exponential(size=int(below.sum()))
        out[above] = hi[above] - self.np_random.exponential(size=int(above.sum()))
        out[free] = self.np_random.normal(size=int(free.sum()))
        return out.astype(self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return bool(x.shape == self.shape and np.all(x >= self.low) and np.all(x <= self.high))

    __contains__ = contains

    def __repr__(self):
        return "Box(%s, %s, %s, %s)" % (self.low.min(), self.high.max(), self.shape,
                                         self.dtype.name)


def box(low, high, n):
    """A float32 box of n dimensions, gymnasium's when available."""
    if _GymBox is not None:
        return _GymBox(low=low, high=high, shape=(n,), dtype=np.float32)
    return Box(low, high, (n,), np.float32)
