"""cosim's shared noise generator (components/noise.py; its C half, fmus_src/common/cfmu/noise.h,
is held to it by the C IMU's bit-for-bit test in tests/fmus/test_c_fmus.py)."""

import math
import pickle

import numpy as np
from scipy import stats

from components.noise import Noise


def test_pcg64_xsl_rr_steps_as_published():
    """The 128-bit LCG advanced, then the xor of its halves rotated right by its top six bits."""
    g = Noise(42)
    s0 = g.state
    x = g.next64()
    s1 = (s0 * 0x2360ED051FC65DA44385DF649FCCF645 + g.inc) % 2**128
    assert g.state == s1 and g.inc % 2 == 1
    xored, rot = ((s1 >> 64) ^ s1) % 2**64, s1 >> 122
    assert x == ((xored >> rot) | (xored << (64 - rot))) % 2**64


def test_the_bits_are_numpys_pcg64_from_the_same_state():
    """Another implementation of PCG64 (numpy's), put in the same state, gives the same bits."""
    g = Noise(123, 1)
    bg = np.random.PCG64()
    st = bg.state
    st["state"] = {"state": g.state, "inc": g.inc}
    bg.state = st
    assert [g.next64() for _ in range(2000)] == [int(x) for x in bg.random_raw(2000)]


def test_the_same_seed_the_same_numbers_another_seed_or_stream_others():
    a, b = Noise(7), Noise(7)
    assert [a.normal() for _ in range(50)] == [b.normal() for _ in range(50)]
    firsts = {Noise(s, k).next64() for s in (0, 1, 2, -1, 7919) for k in (0, 1)}
    assert len(firsts) == 10


def test_uniform_and_normal_variates_have_their_distributions():
    g = Noise(3)
    u = np.array([g.uniform() for _ in range(20000)])
    assert u.min() >= 0.0 and u.max() < 1.0
    assert stats.kstest(u, "uniform").pvalue > 1e-3
    z = np.array(g.normals(20000))
    assert abs(z.mean()) < 4 / math.sqrt(20000) and abs(z.std() - 1) < 0.02
    assert stats.kstest(z, "norm").pvalue > 1e-3
    assert abs(np.corrcoef(z[:-1], z[1:])[0, 1]) < 0.03  # the polar method's pairs are independent


def test_a_generator_pickles_and_goes_on_where_it_was():
    g = Noise(11)
    g.normal()  # a spare normal is held
    h = pickle.loads(pickle.dumps(g))
    assert [g.normal() for _ in range(9)] == [h.normal() for _ in range(9)]


def test_reseeding_goes_on_with_stream_1_of_the_new_seed_as_the_c_layer_does():
    g, h = Noise(5, offset=7919), Noise(5 + 7919)
    assert g.next64() == h.next64()  # the offset is part of the seed
    g.reseed(5)  # the same seed again: nothing changes
    assert g.next64() == h.next64()
    g.reseed(9)
    assert g.normals(5) == Noise(9 + 7919, 1).normals(5) and g.seed == 9
    assert pickle.loads(pickle.dumps(g)).seed == 9
