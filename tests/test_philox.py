"""The counter-based unit normals (inthydro.fluctuations.philox, stream.PhiloxNormals) against
independent truths: Random123's known-answer vectors for Philox4x32-10; numpy's own ziggurat
(``Generator.standard_normal``) given the same 64-bit numbers; the numpy implementation for the
numba kernel, to the bit; any block of the whole grid's sample equal to that part of the whole
(a process's block under any decomposition, any thread count); and the distribution: moments and
a Kolmogorov–Smirnov test at a fixed seed, tolerances from the standard errors."""
import math

import numpy as np
import pytest
from scipy import stats

from inthydro.fluctuations import philox, stream
from inthydro.parallel import Layout

needs_numba = pytest.mark.skipif(not philox.AVAILABLE, reason="numba is not installed")

#: Random123's kat_vectors for philox4x32 with 10 rounds: counter (4 words), key (2 words),
#: output (4 words) (Salmon et al., SC'11; the Random123 distribution's tests)
KAT = [((0, 0, 0, 0), (0, 0), (0x6627E8D5, 0xE169C58D, 0xBC57AC4C, 0x9B00DBD8)),
       ((0xFFFFFFFF,) * 4, (0xFFFFFFFF,) * 2, (0x408F276D, 0x41C83B0E, 0xA20BC7C6, 0x6D5451FD)),
       ((0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344), (0xA4093822, 0x299F31D0),
        (0xD16CFE09, 0x94FDCCEB, 0x5001E420, 0x24126EA1))]
IDS = np.array([0x1234567, 0x89ABCDEF, 0x2468ACE], dtype=np.uint64)


class BlockLayout(Layout):
    """The layout of one process's block ``block`` (slices) of a grid of ``shape``, as a rank
    of a distributed run holds it, without MPI (what the normals read of a layout)."""

    def __init__(self, shape, block):
        super().__init__(shape)
        self.local_slice = tuple(block)
        self.size = 2                                   # distributed: a block, not the whole


@pytest.mark.parametrize("counter, key, expected", KAT)
def test_philox4x32_10_gives_random123s_known_answers(counter, key, expected):
    assert tuple(int(w) for w in philox.philox4x32(counter, key)) == expected


def test_ziggurat_is_numpys_given_the_same_64_bit_numbers():
    """Fed the raw numbers of a PCG64 stream, :func:`philox.ziggurat` gives numpy's
    ``standard_normal`` of that stream to its tables' last bits (ours are computed here from
    r = 3.6541528853610088; numpy's are printed constants) — the rare rejections (wedges and
    the tail) included, taking exactly as many numbers."""
    n = 200_000
    bits = np.random.PCG64(7)
    raw = np.random.PCG64()
    raw.state = bits.state
    want = np.random.Generator(bits).standard_normal(n)
    numbers = iter(raw.random_raw(n + n // 10).tolist())
    got = np.array([philox.ziggurat(next(numbers), lambda: next(numbers)) for _ in range(n)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
    assert np.max(np.abs(want)) > philox.R            # the tail was drawn
    after = np.random.PCG64()
    after.state = bits.state
    assert next(numbers) == int(after.random_raw())   # the same count of numbers taken


def test_the_tables_are_marsaglia_and_tsangs():
    """Layer i ≥ 1 (edges x_1 < … < x_255 = r) is the rectangle ``[0, x_i] × [f(x_i),
    f(x_{i-1})]`` (``f(x_0) = 1``), of area v; the base strip with its tail is v too (its width
    ``x_0 = v/f(r)``); the acceptance bounds are the ratios of successive edges."""
    ki, wi, fi = philox.KI, philox.WI, philox.FI
    x = wi * 2.0 ** 52
    assert x[-1] == philox.R and np.all(np.diff(x[1:]) > 0) and x[1] > 0
    np.testing.assert_allclose(fi[1:], np.exp(-0.5 * x[1:] ** 2), rtol=1e-15)
    assert fi[0] == 1.0
    np.testing.assert_allclose(x[1:] * (fi[:-1] - fi[1:]), philox.V, rtol=1e-9)
    assert x[0] * fi[-1] == pytest.approx(philox.V, rel=1e-14)
    np.testing.assert_allclose(ki[2:] / 2.0 ** 52, x[1:-1] / x[2:], rtol=1e-15, atol=2 ** -52)
    assert ki[0] / 2.0 ** 52 == pytest.approx(philox.R / x[0], rel=1e-15) and ki[1] == 0


@needs_numba
@pytest.mark.parametrize("parallel", [False, True])
def test_the_kernel_is_the_numpy_definition_to_the_bit(parallel):
    """The fused kernel (serial and parallel compilations) against :func:`philox.normals`, rows
    of odd length and start (pairs cut at both ends) and the rejected draws among them."""
    shape, components = (37, 29), 3
    out = np.empty((components,) + shape)
    starts = philox.row_starts(shape, (slice(0, 37), slice(0, 29)), components)
    kernel = philox.philox_rows.parallel if parallel else philox.philox_rows.serial
    kernel(out.reshape(-1, 29), starts, IDS, philox.KI, philox.WI, philox.FI)
    want = philox.normals(IDS, np.arange(out.size)).reshape(out.shape)
    np.testing.assert_array_equal(out, want)
    r = philox.first_draws(IDS, np.arange(out.size))
    idx = (r & np.uint64(0xFF)).astype(int)
    assert np.sum((r >> np.uint64(9)) & np.uint64(0x000FFFFFFFFFFFFF) >= philox.KI[idx]) > 10


@pytest.mark.parametrize("shape, block", [
    ((16, 12), (slice(5, 11), slice(0, 12))),            # a slab
    ((8, 10, 6), (slice(0, 4), slice(5, 10), slice(0, 6))),    # a pencil
    ((9, 7, 5), (slice(3, 8), slice(1, 6), slice(2, 5))),      # odd offsets in every axis
    ((33,), (slice(11, 30),))])
def test_a_block_is_its_part_of_the_whole_sample(shape, block):
    """Any process's block of a sample, on 1 or 2 threads, is that part of the whole grid's
    sample drawn on one process: the same realization on any number of ranks; each sample
    takes two words of the run's Generator."""
    components = 4
    whole = stream.PhiloxNormals(Layout(shape)).draw(stream.generator(3), components)
    for threads in (1, 2):
        run = stream.generator(3)
        part = stream.PhiloxNormals(BlockLayout(shape, block), threads).draw(run, components)
        np.testing.assert_array_equal(part, whole[(slice(None),) + block])
        expected = stream.generator(3)
        expected.integers(0, 1 << 64, size=2, dtype=np.uint64)
        assert run.bit_generator.state == expected.bit_generator.state


def test_the_chunked_pcg64_block_is_its_part_of_the_whole_sample():
    """``generator = "pcg64"`` on a distributed layout: a block is that part of the serial
    sample (its chunks drawn where the block meets them), and so is the plain sample."""
    shape, components = (40, 30, 31), 3                  # 111600 numbers: 4 chunks
    block = (slice(13, 29), slice(4, 30), slice(0, 31))
    whole = stream.ChunkedPCG64(Layout(shape)).draw(stream.generator(5), components)
    part = stream.ChunkedPCG64(BlockLayout(shape, block)).draw(stream.generator(5), components)
    np.testing.assert_array_equal(part, whole[(slice(None),) + block])
    plain = stream.ChunkedPCG64(BlockLayout(shape, block)).plain(stream.generator(5), 2)
    np.testing.assert_array_equal(
        plain, stream.generator(5).standard_normal((2,) + shape)[(slice(None),) + block])


def test_the_normals_are_standard_normal():
    """4·10⁶ numbers of 100 samples (fixed seed): mean, variance, the fourth moment within 4
    standard errors of 0, 1, 3; the Kolmogorov–Smirnov test of 10⁶ of them against Φ and of
    the lag-one products (neighbours in a sample, and the same point in successive samples)
    against zero mean; the tail beyond 4σ at its expected frequency within 4 standard
    errors."""
    normals = stream.PhiloxNormals(Layout((100, 100)), 2)
    rng = stream.generator(2026)
    z = np.stack([normals.draw(rng, 4) for _ in range(100)]).reshape(100, -1)
    n = z.size
    assert abs(z.mean()) < 4 / math.sqrt(n)
    assert abs(z.var() - 1) < 4 * math.sqrt(2 / n)
    assert abs(np.mean(z ** 4) - 3) < 4 * math.sqrt(96 / n)
    assert stats.kstest(z.reshape(-1)[:1_000_000], "norm").pvalue > 1e-3
    for products in (z[:, 1:] * z[:, :-1], z[1:] * z[:-1]):
        assert abs(products.mean()) < 4 / math.sqrt(products.size)
    p = 2 * stats.norm.sf(4)
    assert abs(np.mean(np.abs(z) > 4) - p) < 4 * math.sqrt(p * (1 - p) / n)


def test_the_generator_names_are_the_schemas():
    """The case schema offers :data:`~inthydro.fluctuations.names.GENERATORS` without importing
    the stream: the same names as :data:`stream.NORMALS`, the default first."""
    from inthydro.fluctuations.names import GENERATORS
    assert tuple(stream.NORMALS) == GENERATORS and stream.DEFAULT == GENERATORS[0]
    with pytest.raises(ValueError, match=r"generator='mt19937': must be one of philox, pcg64"):
        stream.unit_normals("mt19937", Layout((4, 4)))


def test_without_numba_the_numpy_path_draws_the_same_numbers(monkeypatch):
    """Where numba is missing the stream draws with :func:`philox.normals`: the same sample."""
    shape, block = (12, 10), (slice(3, 9), slice(0, 10))
    want = stream.PhiloxNormals(BlockLayout(shape, block)).draw(stream.generator(4), 3)
    monkeypatch.setattr(philox, "AVAILABLE", False)
    got = stream.PhiloxNormals(BlockLayout(shape, block)).draw(stream.generator(4), 3)
    np.testing.assert_array_equal(got, want)
