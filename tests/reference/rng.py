"""The generator, in pure Python: SplitMix64 seeding xoshiro256**, with
bounded integers by multiply-shift (``docs/simulation.md``)."""

from __future__ import annotations

from context_discovery.errors import InvalidParameterError
from context_discovery.validation import check_seed

__all__ = ["SplitMix64", "Xoshiro256StarStar"]

_MASK64 = (1 << 64) - 1


# --------------------------------------------------------------------------------------
# Generator
# --------------------------------------------------------------------------------------


class SplitMix64:
    """SplitMix64 (Steele, Lea & Flood 2014), used to seed xoshiro256**.

    >>> hex(SplitMix64(0).next())
    '0xe220a8397b1dcdaf'
    """

    def __init__(self, seed: int) -> None:
        self.state = check_seed(seed)

    def next(self) -> int:
        """The next 64-bit output."""
        self.state = (self.state + 0x9E3779B97F4A7C15) & _MASK64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
        return z ^ (z >> 31)


def _rotl(x: int, k: int) -> int:
    """Rotate the 64-bit word ``x`` left by ``k`` bits."""
    return ((x << k) | (x >> (64 - k))) & _MASK64


class Xoshiro256StarStar:
    """xoshiro256** (Blackman & Vigna 2018), its state seeded by four successive
    :class:`SplitMix64` outputs of ``seed``."""

    def __init__(self, seed: int) -> None:
        splitmix = SplitMix64(seed)
        self.s = [splitmix.next() for _ in range(4)]

    def next(self) -> int:
        """The next 64-bit output."""
        s = self.s
        result = (_rotl((s[1] * 5) & _MASK64, 7) * 9) & _MASK64
        t = (s[1] << 17) & _MASK64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = _rotl(s[3], 45)
        return result

    def bounded(self, n: int) -> int:
        """An integer in ``[0, n)`` from exactly one :meth:`next` draw: Lemire's
        multiply-shift without rejection, ``((next() >> 32) * n) >> 32``, for
        ``1 <= n <= 2**32``."""
        if not 1 <= n <= 1 << 32:
            raise InvalidParameterError(f"bounded(n) needs 1 <= n <= 2**32, got {n}")
        return ((self.next() >> 32) * n) >> 32
