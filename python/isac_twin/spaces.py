"""Spaces for parallel_env: Gymnasium's where `gymnasium` imports, else these small classes.

Debian 12 packages neither Gymnasium nor PettingZoo, so the package carries minimal spaces with
the attributes and methods PettingZoo's checks and the usual training code use: `shape`,
`dtype`, `n` (Discrete), `low`/`high` (Box), `spaces` (Dict), `sample()`, `contains()` (and
`in`), `seed()` and `np_random`. They are not Gymnasium spaces: `isinstance(s,
gymnasium.spaces.Space)` is false and Gymnasium's wrappers and utilities do not know them.
"""

import numpy as np

try:  # pragma: no cover - taken only where Gymnasium is installed
    from gymnasium.spaces import Box, Dict, Discrete

    USING_GYMNASIUM = True
except ImportError:
    USING_GYMNASIUM = False

    class _Space:
        """What every space has: a shape, a dtype and its own seeded generator."""

        def __init__(self, shape, dtype, seed=None):
            self.shape = None if shape is None else tuple(shape)
            self.dtype = None if dtype is None else np.dtype(dtype)
            self._np_random = None
            if seed is not None:
                self.seed(seed)

        @property
        def np_random(self):
            """The space's generator (seeded from OS entropy unless seed() was called)."""
            if self._np_random is None:
                self.seed()
            return self._np_random

        def seed(self, seed=None):
            """Seeds the generator; returns the seeds used, as Gymnasium does."""
            self._np_random = np.random.default_rng(seed)
            return [seed]

        def __contains__(self, x):
            return self.contains(x)

    class Discrete(_Space):
        """The integers start .. start + n - 1."""

        def __init__(self, n, seed=None, start=0):
            if int(n) <= 0:
                raise ValueError("Discrete: n must be positive")
            self.n = np.int64(n)
            self.start = np.int64(start)
            super().__init__((), np.int64, seed)

        def sample(self, mask=None):
            if mask is not None:
                allowed = np.flatnonzero(np.asarray(mask, dtype=np.int8))
                if len(allowed) == 0:
                    return self.start
                return np.int64(self.start + self.np_random.choice(allowed))
            return np.int64(self.start + self.np_random.integers(self.n))

        def contains(self, x):
            if isinstance(x, (int, np.integer)):
                v = int(x)
            elif isinstance(x, np.ndarray) and x.shape == () and np.issubdtype(x.dtype, np.integer):
                v = int(x)
            else:
                return False
            return bool(self.start <= v < self.start + self.n)

        def __repr__(self):
            return f"Discrete({self.n})" if self.start == 0 else f"Discrete({self.n}, start={self.start})"

        def __eq__(self, other):
            return isinstance(other, Discrete) and self.n == other.n and self.start == other.start

    class Box(_Space):
        """Arrays of `shape` with every entry in [low, high] (bounds may be infinite)."""

        def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
            shape = tuple(shape) if shape is not None else np.shape(low)
            self.low = np.full(shape, low, dtype=dtype)
            self.high = np.full(shape, high, dtype=dtype)
            super().__init__(shape, dtype, seed)

        def sample(self, mask=None):
            del mask
            low, high = self.low.astype(np.float64), self.high.astype(np.float64)
            out = np.empty(self.shape)
            both = np.isfinite(low) & np.isfinite(high)
            out[both] = self.np_random.uniform(low[both], high[both])
            below = np.isfinite(high) & ~np.isfinite(low)
            above = np.isfinite(low) & ~np.isfinite(high)
            neither = ~np.isfinite(low) & ~np.isfinite(high)
            out[below] = high[below] - self.np_random.exponential(size=int(below.sum()))
            out[above] = low[above] + self.np_random.exponential(size=int(above.sum()))
            out[neither] = self.np_random.normal(size=int(neither.sum()))
            return out.astype(self.dtype)

        def contains(self, x):
            if not isinstance(x, np.ndarray):
                try:
                    x = np.asarray(x, dtype=self.dtype)
                except (ValueError, TypeError):
                    return False
            return bool(
                np.can_cast(x.dtype, self.dtype)
                and x.shape == self.shape
                and np.all(x >= self.low)
                and np.all(x <= self.high)
            )

        def __repr__(self):
            return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"

        def __eq__(self, other):
            return (
                isinstance(other, Box)
                and self.shape == other.shape
                and self.dtype == other.dtype
                and np.array_equal(self.low, other.low)
                and np.array_equal(self.high, other.high)
            )

    class Dict(_Space):
        """A dict of named subspaces; samples are dicts with the same keys."""

        def __init__(self, spaces, seed=None):
            self.spaces = dict(spaces)
            super().__init__(None, None, None)
            if seed is not None:
                self.seed(seed)

        def seed(self, seed=None):
            """Seeds this space and, from it, every subspace (in key order)."""
            super().seed(seed)
            seeds = [seed]
            for key in self.spaces:
                sub = int(self._np_random.integers(2**31 - 1))
                seeds += self.spaces[key].seed(sub)
            return seeds

        def sample(self, mask=None):
            del mask
            return {key: space.sample() for key, space in self.spaces.items()}

        def contains(self, x):
            return (
                isinstance(x, dict)
                and set(x.keys()) == set(self.spaces.keys())
                and all(self.spaces[k].contains(x[k]) for k in self.spaces)
            )

        def __getitem__(self, key):
            return self.spaces[key]

        def keys(self):
            return self.spaces.keys()

        def __repr__(self):
            return "Dict(" + ", ".join(f"{k!r}: {v!r}" for k, v in self.spaces.items()) + ")"

        def __eq__(self, other):
            return isinstance(other, Dict) and self.spaces == other.spaces
