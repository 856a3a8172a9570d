"""cosim's noise generator: one definition, in Python here and in C (``fmus_src/common/cfmu/noise.h``).

A C FMU and its Python twin draw the same numbers from the same seed, bit for bit, so the
two can be compared exactly. numpy's generators cannot be shared that way (their normal
variates come from tables inside numpy), so both twins use this small one:

- the bits: PCG64, O'Neill's PCG-XSL-RR 128/64 (a 128-bit LCG, multiplier
  0x2360ED051FC65DA44385DF649FCCF645, output the xor of the halves rotated by the top six
  bits), the state advanced before each output;
- the seed: a stream ``(seed, stream)`` sets the state and the (odd) increment from four
  SplitMix64 outputs of ``seed`` (as an unsigned 64-bit number) xor ``stream`` times the
  golden ratio constant, then advances once;
- uniform on [0, 1): the top 53 bits times 2**-53;
- normal: Marsaglia's polar method (pairs, the second kept for the next call), which needs
  only ``log`` and ``sqrt``: C's and Python's ``math`` are the same libm.
"""

from __future__ import annotations

import math

__all__ = ["Noise"]

_M128 = (1 << 128) - 1
_M64 = (1 << 64) - 1
_MULT = 0x2360ED051FC65DA44385DF649FCCF645
_GOLDEN = 0x9E3779B97F4A7C15
_TWO_M53 = 1.0 / 9007199254740992.0


def _splitmix64(z: int) -> tuple[int, int]:
    z = (z + _GOLDEN) & _M64
    x = z
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _M64
    return z, x ^ (x >> 31)


class Noise:
    """A seeded stream of uniform and normal variates (the same as ``fmus_src/common/cfmu/noise.h``)."""

    __slots__ = ("state", "inc", "spare", "has_spare", "seed", "offset")

    def __init__(self, seed: int, stream: int = 0, offset: int = 0) -> None:
        """Seed the stream ``stream`` of ``seed + offset`` (``offset``: a model's second stream)."""
        self.seed, self.offset = seed, offset
        self._start(seed + offset, stream)

    def reseed(self, seed: int) -> None:
        """Go on with the noise of another seed: stream 1 of ``seed + offset`` (a branch of a study).

        The rule of the C layer (``casadi_model.c``), which sees a seed that differs from the
        one it last started from: the same seed set again changes nothing.
        """
        if seed != self.seed:
            self.seed = seed
            self._start(seed + self.offset, 1)

    def _start(self, seed: int, stream: int) -> None:
        z = ((seed & _M64) ^ ((stream * _GOLDEN) & _M64)) & _M64
        words = []
        for _ in range(4):
            z, w = _splitmix64(z)
            words.append(w)
        self.state = (words[0] << 64) | words[1]
        self.inc = (((words[2] << 64) | words[3]) << 1 | 1) & _M128
        self.spare = 0.0
        self.has_spare = False
        self.next64()

    def next64(self) -> int:
        """Return the next 64 random bits."""
        s = self.state = (self.state * _MULT + self.inc) & _M128
        x = ((s >> 64) ^ s) & _M64
        rot = s >> 122
        return ((x >> rot) | (x << ((-rot) & 63))) & _M64

    def uniform(self) -> float:
        """Return a uniform variate on [0, 1)."""
        return (self.next64() >> 11) * _TWO_M53

    def normal(self) -> float:
        """Return a standard normal variate."""
        if self.has_spare:
            self.has_spare = False
            return self.spare
        while True:
            u = 2.0 * self.uniform() - 1.0
            v = 2.0 * self.uniform() - 1.0
            s = u * u + v * v
            if 0.0 < s < 1.0:
                f = math.sqrt(-2.0 * math.log(s) / s)
                self.spare, self.has_spare = v * f, True
                return u * f

    def normals(self, n: int) -> list[float]:
        """Return ``n`` standard normal variates."""
        return [self.normal() for _ in range(n)]

    def __getstate__(self) -> tuple[int, int, float, bool, int, int]:
        return self.state, self.inc, self.spare, self.has_spare, self.seed, self.offset

    def __setstate__(self, st: tuple[int, int, float, bool, int, int]) -> None:
        self.state, self.inc, self.spare, self.has_spare, self.seed, self.offset = st
