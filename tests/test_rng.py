"""Golden values of the generator (docs/simulation.md, "Generator"), in the
pure-Python reference and in the Rust core."""

import numpy as np
import pytest
from reference import SplitMix64, Xoshiro256StarStar

from context_discovery import _native

# Vigna's reference C code (splitmix64.c, xoshiro256starstar.c), state seeded with
# four SplitMix64 outputs.
SPLITMIX64_SEED0 = [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F, 0xF88BB8A8724C81EC]
XOSHIRO_FIRST5 = {
    0: [0x99EC5F36CB75F2B4, 0xBF6E1F784956452A, 0x1A5F849D4933E6E0, 0x6AA594F1262D2D2C,
        0xBBA5AD4A1F842E59],
    42: [0x15780B2E0C2EC716, 0x6104D9866D113A7E, 0xAE17533239E499A1, 0xECB8AD4703B360A1,
         0xFDE6DC7FE2EC5E64],
    2**64 - 1: [0x8F5520D52A7EAD08, 0xC476A018CAA1802D, 0x81DE31C0D260469E],
}


def test_splitmix64_published_first_output():
    assert SplitMix64(0).next() == 0xE220A8397B1DCDAF


def test_splitmix64_first_outputs():
    sm = SplitMix64(0)
    assert [sm.next() for _ in range(4)] == SPLITMIX64_SEED0


def test_xoshiro_state_is_four_splitmix_outputs():
    assert Xoshiro256StarStar(0).s == SPLITMIX64_SEED0


@pytest.mark.parametrize("seed", sorted(XOSHIRO_FIRST5))
def test_xoshiro_first_outputs(seed):
    rng = Xoshiro256StarStar(seed)
    expected = XOSHIRO_FIRST5[seed]
    assert [rng.next() for _ in expected] == expected


def test_bounded_golden_values():
    rng = Xoshiro256StarStar(0)
    assert [rng.bounded(6) for _ in range(10)] == [3, 4, 0, 2, 4, 5, 2, 3, 5, 5]
    rng = Xoshiro256StarStar(42)
    assert [rng.bounded(1000) for _ in range(5)] == [83, 378, 680, 924, 991]


def test_bounded_is_multiply_shift_of_one_draw():
    a, b = Xoshiro256StarStar(7), Xoshiro256StarStar(7)
    for n in [1, 2, 3, 4, 7, 1000, 2**31 + 11, 2**32]:
        for _ in range(20):
            assert a.bounded(n) == ((b.next() >> 32) * n) >> 32
    # bounded(1) is always 0 but still consumes a draw; bounded(2**32) is the high word.
    a, b = Xoshiro256StarStar(3), Xoshiro256StarStar(3)
    assert a.bounded(1) == 0
    b.next()
    assert a.next() == b.next()
    assert a.bounded(2**32) == b.next() >> 32


@pytest.mark.parametrize("n", [0, -1, 2**32 + 1])
def test_bounded_rejects_out_of_range(n):
    with pytest.raises(ValueError, match="bounded"):
        Xoshiro256StarStar(0).bounded(n)


@pytest.mark.parametrize("seed", [-1, 2**64])
def test_reference_generator_rejects_bad_seed(seed):
    with pytest.raises(ValueError, match="seed"):
        Xoshiro256StarStar(seed)


@pytest.mark.parametrize("seed", [0, 1, 42, 12345, 2**32, 2**63, 2**64 - 1])
def test_rust_generator_matches_reference(seed):
    native = np.asarray(_native.rng_first_values(seed, 1000))
    assert native.dtype == np.uint64
    rng = Xoshiro256StarStar(seed)
    assert [int(v) for v in native] == [rng.next() for _ in range(1000)]


@pytest.mark.parametrize("seed", sorted(XOSHIRO_FIRST5))
def test_rust_generator_golden_values(seed):
    expected = XOSHIRO_FIRST5[seed]
    native = np.asarray(_native.rng_first_values(seed, len(expected)))
    assert [int(v) for v in native] == expected
