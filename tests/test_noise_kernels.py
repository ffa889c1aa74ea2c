"""The fast path of a fluctuating step (docs/theory/fluctuations.md#fluctuations): the unit noise
drawn in chunks on several threads by its documented rule, the same numbers on any number of
threads; the fused random fluxes (inthydro.fluctuations.kernels) against the numpy reference; the
random stress by its independent components in both models' rhs; and the buffered stochastic step
against its tableau evaluated the plain way."""
import math

import numpy as np
import pytest

from inthydro import Grid, Interpolant, kernel
from inthydro.fluctuations import kernels, stream
from inthydro.fluctuations.noise import RandomFluxes
from inthydro.fluid import IdealGas, Tait, Transport, VanDerWaals
from inthydro.models.layout import symmetric_pairs
from inthydro.parallel import Layout
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.integrators import Equation, stochastic_stages
from inthydro.tableaus import STOCHASTIC_STAGES

KB = 1e-2
TRANSPORT = {"all": Transport(0.05, 0.02, 0.08), "viscous": Transport(0.05, 0.02, 0.0),
             "shear only": Transport(0.05, 0.0, 0.08), "bulk only": Transport(0.0, 0.03, 0.0),
             "heat only": Transport(0.0, 0.0, 0.08)}
TAIT = Tait(rest_density=1.0, sound_speed=1.3, exponent=7.0, background_pressure=0.2,
            heat_capacity=1.5)
FLUIDS = {"ideal": (IdealGas(1.0, 1.4), None), "ideal at T0": (IdealGas(1.0, 1.4), 1.3),
          "tait at T0": (TAIT, 1.0)}
needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")


def _model(name, shape, eos, tr, T0=None, fused=None):
    grid = Grid(shape)
    if name == "navier-stokes":
        return NavierStokesModel(grid, eos, tr, isothermal=T0, fused=fused)
    return IntegralModel(Interpolant(grid, kernel("gaussian", 0.5)), eos, tr, isothermal=T0,
                         fused=fused)


def _state(model, rng):
    shape, d = model.grid.shape, model.ndim
    return model.conserved(1.0 + 0.1 * rng.standard_normal(shape),
                           0.2 * rng.standard_normal((d,) + shape),
                           1.0 + 0.1 * rng.standard_normal(shape))


def test_unit_noise_follows_its_chunk_rule_on_any_number_of_threads():
    """``generator = "pcg64"``: a sample of several chunks (and a short last one) is, chunk i,
    the normals of ``Generator(PCG64(SeedSequence(k_i)))`` with ``k_i`` the i-th pair of words
    the run's Generator draws — on 1, 2 and 3 threads alike, the run's Generator advanced by
    exactly those draws (what a restart restores)."""
    shape = (3, 5, 4001)                          # 60015 numbers: chunks of CHUNK and a rest
    n = math.prod(shape)
    chunks = -(-n // stream.CHUNK)
    assert chunks >= 2 and n % stream.CHUNK
    rng = stream.generator(11)
    keys = rng.integers(0, 1 << 64, size=(chunks, 2), dtype=np.uint64).tolist()
    want = np.concatenate([np.random.Generator(np.random.PCG64(np.random.SeedSequence(k)))
                           .standard_normal(min(stream.CHUNK, n - i * stream.CHUNK))
                           for i, k in enumerate(keys)]).reshape(shape)
    after = rng.bit_generator.state
    for threads in (1, 2, 3):
        run = stream.generator(11)
        out = np.empty(shape)
        normals = stream.ChunkedPCG64(Layout(shape[1:]), threads)
        assert normals.draw(run, shape[0], out=out) is out
        np.testing.assert_array_equal(out, want)
        assert run.bit_generator.state == after
    with pytest.raises(ValueError, match="must be a C-contiguous float64 array of shape"):
        stream.ChunkedPCG64(Layout(shape[1:]), 2).draw(stream.generator(1), shape[0],
                                                       out=np.empty(shape)[..., ::2])


@needs_numba
@pytest.mark.parametrize("shape", [(16,), (16, 12), (8, 10, 6)])
@pytest.mark.parametrize("fluid", list(FLUIDS))
@pytest.mark.parametrize("samples", [1, 2])
def test_fused_random_fluxes_are_the_numpy_ones(shape, fluid, samples, rng):
    """One pass of :func:`kernels.random_fluxes` gives the numpy path's Σ (by its independent
    components, from :meth:`RandomFluxes.fluxes`' full tensor) and Q to 1e-13, for the noise of
    one sample or of two with weights, for every transport (η, ζ, κ each zero or not)."""
    eos, T0 = FLUIDS[fluid]
    for tr in TRANSPORT.values():
        model = _model("integral", shape, eos, tr, T0)
        fast, slow = RandomFluxes(model, KB), RandomFluxes(model, KB, fused=False)
        assert fast.fused and not slow.fused
        y = _state(model, rng)
        z = [fast.sample(rng) for _ in range(samples)]
        weights = (1.0, 0.37)[:samples]
        got = fast.packed(y, z, 0.7, weights)
        want = slow.packed(y, z, 0.7, weights)
        noise = z[0] if samples == 1 else z[0] + 0.37 * z[1]
        _, full, heat = slow.fluxes(y, noise, 0.7)
        for a, b in (want[0] is not None) * symmetric_pairs(model.ndim)[0]:
            np.testing.assert_array_equal(want[0][symmetric_pairs(model.ndim)[1][a, b]],
                                          full[a, b])
        for g, w in zip(got, want):
            assert (g is None) == (w is None)
            if w is not None:
                assert np.abs(g - w).max() <= 1e-13 * np.abs(w).max()
        assert (got[1] is None) == (heat is None)


def test_fused_noise_is_refused_where_it_does_not_apply():
    model = _model("integral", (8, 6), VanDerWaals(1.0, 1.4, 0.1, 0.1), TRANSPORT["all"])
    assert not RandomFluxes(model, KB).fused
    with pytest.raises(ValueError, match=r"^fused=True: no fused random fluxes for .*ideal gas$"):
        RandomFluxes(model, KB, fused=True)


@pytest.mark.parametrize("name", ["integral", "navier-stokes"])
@pytest.mark.parametrize("fused", [None, False])
@pytest.mark.parametrize("T0", [None, 1.3])
def test_the_rhs_takes_the_stress_by_its_independent_components(name, fused, T0, rng):
    """``rhs(y, random=(Σ, Q))`` with Σ as its ``d(d+1)/2`` independent components is the rhs
    with the full symmetric tensor, to round-off (3D, fused kernels and numpy path); for the
    integral model also with Σ and Q written into its forward batch (:meth:`random_batch`)."""
    model = _model(name, (8, 10, 6), IdealGas(1.0, 1.4), TRANSPORT["all"], T0, fused=fused)
    assert model.fused == (fused is None and kernels.AVAILABLE)
    y = _state(model, rng)
    fluxes = RandomFluxes(model, KB)
    z = fluxes.sample(rng)
    _, full, heat = fluxes.fluxes(y, z)
    packed, _ = fluxes.packed(y, z)
    want = model.rhs(y, random=(full, heat))
    got = model.rhs(y, random=(packed, heat))
    assert np.abs(got - want).max() <= 1e-14 * np.abs(want).max()
    if name == "integral":
        sig, q = model.random_batch()
        fluxes.packed(y, z, out=(sig, q))
        assert (q is None) == (heat is None)
        in_batch = model.rhs(y, random=(sig, q))
        assert np.abs(in_batch - want).max() <= 1e-14 * np.abs(want).max()


def _plain_step(stages, model, fluxes, y, z, dt):
    """The tableau as the formula reads, every array new: ``y_i = a_i y + c_i (y_{i−1} + Δt
    f + √Δt g (w_i·z))`` with the noise combined first and the full stress (the numpy path)."""
    previous = y
    for a, c, weights in stages:
        noise = weights[0] * z[0]
        for w, sample in zip(weights[1:], z[1:]):
            noise = noise + w * sample
        _, stress, heat = fluxes.fluxes(previous, noise, 1.0 / math.sqrt(dt))
        stage = previous + dt * model.rhs(previous, random=(stress, heat))
        previous = a * y + c * stage
    return previous


@pytest.mark.parametrize("name", ["integral", "navier-stokes"])
@pytest.mark.parametrize("integrator", ["rk3-stochastic", "euler-maruyama"])
@pytest.mark.parametrize("fused", [None, False])
@pytest.mark.parametrize("transport", ["all", "heat only"])
def test_the_buffered_stochastic_step_is_its_tableau(name, integrator, fused, transport, rng):
    """Two steps of the buffered stepper (noise into kept buffers, stages in place, the fused
    random fluxes where they apply) equal the tableau evaluated the plain way with the same
    samples to round-off, with a random stress and heat current or a heat current alone;
    ``y`` is left alone and ``step(y, out)`` writes into ``out``."""
    model = _model(name, (16, 12), IdealGas(1.0, 1.4), TRANSPORT[transport], fused=fused)
    stages = STOCHASTIC_STAGES[integrator]
    y0 = _state(model, rng)
    dt = 1e-3
    fluxes = RandomFluxes(model, KB, fused=fused)
    step = stochastic_stages(stages)(Equation(model.rhs, fluxes, stream.generator(4)),
                                     dt)
    draws = stream.generator(4)
    keep = y0.copy()
    y, want = y0, y0
    for _ in range(2):
        z = [fluxes.sample(draws) for _ in stages[0][2]]
        want = _plain_step(stages, model, fluxes, want, z, dt)
        y = step(y)
        assert np.abs(y - want).max() <= 1e-13 * np.abs(want).max()
    np.testing.assert_array_equal(y0, keep)
    out = np.empty_like(y0)
    z = [fluxes.sample(draws) for _ in stages[0][2]]
    assert step(y, out) is out
    want = _plain_step(stages, model, fluxes, want, z, dt)
    assert np.abs(out - want).max() <= 1e-13 * np.abs(want).max()
