"""The fused kernels (inthydro.models.fused, numba) against the numpy path they replace, which
stays the reference: the same tendency to round-off in every configuration they take, the same
transforms, and the numpy path wherever they do not apply; the buffered RK4 step against its
formula."""
import math

import numpy as np
import pytest

import inthydro
from inthydro.fluid import IdealGas, LinearEOS, PowerLaw, Tait, Transport, VanDerWaals
from inthydro.models import fused
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.integrators import classic_rk4, ssp_rk3

import os

if os.environ.get("CI") == "true":
    assert fused.AVAILABLE, "numba is a dependency: CI installs it, these tests must run there"
pytestmark = pytest.mark.skipif(not fused.AVAILABLE, reason="numba is not installed")

LINEAR = LinearEOS(rest_density=1.0, sound_speed=1.3, background_pressure=0.1, heat_capacity=1.5)
TAIT = Tait(rest_density=1.0, sound_speed=1.3, exponent=7.0, background_pressure=0.2,
            heat_capacity=1.5)
TRANSPORT = {"all": Transport(0.05, 0.02, 0.08), "viscous": Transport(0.05, 0.02, 0.0),
             "shear only": Transport(0.05, 0.0, 0.08), "bulk only": Transport(0.0, 0.03, 0.0),
             "inviscid": Transport()}
# (eos, isothermal T0): the energy equation with g ∝ ρ and h = T or 1, and isothermal fluids
FLUIDS = {"ideal": (IdealGas(1.0, 1.4), None), "linear": (LINEAR, None),
          "ideal at T0": (IdealGas(1.0, 1.4), 1.3), "tait at T0": (TAIT, 1.0),
          "vdw at T0": (VanDerWaals(1.0, 1.4, a=0.3, b=0.2), 1.5)}


def _state(model, shape, rng):
    d = len(shape)
    return model.conserved(1.0 + 0.1 * rng.standard_normal(shape),
                           0.2 * rng.standard_normal((d,) + shape),
                           1.0 + 0.1 * rng.standard_normal(shape))


def _agree(got, want):
    assert np.abs(got - want).max() <= 1e-13 * np.abs(want).max()


def _random_fluxes(shape, rng):
    """A symmetric random stress and a random heat current
    (docs/theory/fluctuations.md#fluctuations)."""
    d = len(shape)
    stress = 0.01 * rng.standard_normal((d, d) + shape)
    return stress + np.swapaxes(stress, 0, 1), 0.01 * rng.standard_normal((d,) + shape)


@pytest.mark.parametrize("shape", [(16,), (16, 12), (9, 7), (8, 10, 6)])
@pytest.mark.parametrize("quadrature,dealias", [("continuum", False), ("lattice", False),
                                                ("continuum", True)])
@pytest.mark.parametrize("fluid", list(FLUIDS))
def test_fused_integral_tendency_is_the_numpy_one(shape, quadrature, dealias, fluid, rng):
    """One fused pass of the products and of the pairs, the Nyquist modes removed in one read
    and one write pass: the numpy path's tendency to 1e-13, with its transform count, for
    every transport (η, ζ, κ each zero or not)."""
    grid = inthydro.Grid(shape, (2 * math.pi, 5.0, 4.0)[:len(shape)])
    interp = inthydro.Interpolant(grid, inthydro.kernel("wendland-c4", 1.2), quadrature,
                                  dealias=dealias)
    for tr in TRANSPORT.values():
        _integral_agrees(interp, *FLUIDS[fluid], tr, rng)


def _integral_agrees(interp, eos, T0, tr, rng):
    shape = interp.grid.shape
    want_model = IntegralModel(interp, eos, tr, isothermal=T0, fused=False)
    supported = fused.terms_of(want_model.eos) is not None
    if not supported:       # van der Waals' g is not ∝ ρ: refused when asked, numpy otherwise
        with pytest.raises(ValueError, match="^fused=True: no fused kernel"):
            IntegralModel(interp, eos, tr, isothermal=T0, fused=True)
        assert not IntegralModel(interp, eos, tr, isothermal=T0).fused
        return
    model = IntegralModel(interp, eos, tr, isothermal=T0)
    assert model.fused and not want_model.fused
    y = _state(model, shape, rng)
    want = want_model.rhs(y)
    interp.transforms.reset_counts()
    out = np.full_like(y, np.nan)
    got = model.rhs(y, out=out)
    assert got is out
    assert interp.transforms.counts == model.fft_count() == want_model.fft_count()
    _agree(got, want)
    _agree(model.rhs(np.asfortranarray(y), out=np.empty(y.shape, order="F")), want)
    random = _random_fluxes(shape, rng)      # the random fluxes fused too, in their batches
    want = want_model.rhs(y, random=random)
    interp.transforms.reset_counts()
    _agree(model.rhs(y, random=random, out=out), want)
    assert interp.transforms.counts == model.fft_count(random=True)


@pytest.mark.parametrize("shape", [(16,), (16, 12), (9, 7), (8, 10, 6)])
@pytest.mark.parametrize("dealias", [False, True])
@pytest.mark.parametrize("T0", [None, 1.3])
def test_fused_reference_tendency_is_the_numpy_one(shape, dealias, T0, rng):
    """Fused products, fluxes and divergences: the numpy path's tendency to 1e-13, with the
    energy equation of the ideal gas and isothermal, for every transport."""
    grid = inthydro.Grid(shape, 2 * math.pi)
    for tr in TRANSPORT.values():
        _reference_agrees(grid, shape, dealias, T0, tr, rng)


def _reference_agrees(grid, shape, dealias, T0, tr, rng):
    eos = IdealGas(1.0, 1.4)
    want_model = NavierStokesModel(grid, eos, tr, dealias=dealias, isothermal=T0, fused=False)
    model = NavierStokesModel(grid, eos, tr, dealias=dealias, isothermal=T0,
                              transforms=want_model.transforms)
    assert model.fused
    y = _state(model, shape, rng)
    want = want_model.rhs(y)
    _agree(model.rhs(y, out=np.empty_like(y)), want)
    _agree(model.rhs(np.asfortranarray(y)), want)
    random = _random_fluxes(shape, rng)      # the random fluxes join the fused fluxes
    _agree(model.rhs(y, random=random), want_model.rhs(y, random=random))


@pytest.mark.parametrize("name", ["integral", "navier-stokes"])
def test_configurations_without_a_kernel_take_the_numpy_path(name, rng):
    """State-dependent transport, pressure terms of other forms: numpy; the same batches
    through numpy (random fluxes included) give the fused tendency."""
    grid = inthydro.Grid((16, 12), 2 * math.pi)
    interp = inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.5))
    make = ((lambda eos, tr: IntegralModel(interp, eos, tr)) if name == "integral" else
            (lambda eos, tr: NavierStokesModel(grid, eos, tr)))
    varying = Transport(PowerLaw(0.05, 0.0, 0.7), 0.02, 0.08)
    for eos, tr in ((IdealGas(), varying), (VanDerWaals(1.0, 1.4, a=0.3, b=0.2),
                                             TRANSPORT["all"]), (TAIT, TRANSPORT["all"])):
        assert not make(eos, tr).fused
    model = make(IdealGas(), TRANSPORT["all"])
    assert model.fused
    reference = make(IdealGas(), TRANSPORT["all"])
    reference._kernel = None                 # the same batches, through numpy
    y = _state(model, (16, 12), rng)
    stress, heat = _random_fluxes((16, 12), rng)
    _agree(model.rhs(y, random=(stress, heat)), reference.rhs(y, random=(stress, heat)))


@pytest.mark.parametrize("shape", [(8,), (8, 6), (7, 6), (6, 5, 4), (6, 6, 6), (5, 7, 3)])
def test_nyquist_remover_is_the_grids(shape, rng):
    """The one-pass removal (inclusion–exclusion of the commuting projections) equals
    Grid.remove_nyquist, axis by axis, to round-off."""
    grid = inthydro.Grid(shape, 1.0)
    a = rng.standard_normal((3,) + shape)
    want = grid.remove_nyquist(a.copy())
    got = fused.NyquistRemover(grid, 3)(a)
    assert np.abs(got - want).max() <= 1e-14
    spectrum = np.fft.rfftn(got, axes=tuple(range(1, len(shape) + 1)))
    assert np.abs(grid.remove_nyquist_modes(spectrum.copy()) - spectrum).max() <= 1e-13


def _rk4_formula(A, y0, dt):
    k1 = A @ y0
    k2 = A @ (y0 + 0.5 * dt * k1)
    k3 = A @ (y0 + 0.5 * dt * k2)
    k4 = A @ (y0 + dt * k3)
    return y0 + dt / 6 * (k1 + 2 * (k2 + k3) + k4)


def _ssp_rk3_formula(A, y0, dt):
    y1 = y0 + dt * (A @ y0)
    y2 = 0.75 * y0 + 0.25 * (y1 + dt * (A @ y1))
    return (1.0 / 3.0) * y0 + (2.0 / 3.0) * (y2 + dt * (A @ y2))


@pytest.mark.parametrize("stepper, formula, evaluations, tolerance", [
    (classic_rk4, _rk4_formula, 4, 1e-15),      # Kutta's formula, to round-off
    (ssp_rk3, _ssp_rk3_formula, 3, 0.0)])       # Shu & Osher's, to the bit: the same operations
def test_buffered_steppers_are_their_formulas(rng, stepper, formula, evaluations, tolerance):
    """RK4's and SSP-RK3's buffered steps, with an rhs that writes into out= and one that does
    not: their formulas as numpy evaluates them (SSP-RK3 to the bit, the same operations in the
    same order; RK4 to round-off, its sums in another order), ``y`` left alone, the buffers
    reused, ``step(y, out)`` writing into out."""
    A = rng.standard_normal((5, 5))
    y0 = rng.standard_normal((5, 3))
    dt = 0.1
    want = formula(A, y0, dt)
    calls = []

    def writes(y, out=None):
        calls.append(out is not None)
        return np.matmul(A, y, out=out)

    for rhs in (lambda y: A @ y, writes):
        step = stepper(rhs, dt)
        keep = y0.copy()
        for _ in range(2):                       # the second step reuses the buffers
            got = step(y0)
            np.testing.assert_array_equal(y0, keep)
            assert np.abs(got - want).max() <= tolerance * np.abs(want).max()
        out = np.empty_like(y0)
        assert step(y0, out) is out
        np.testing.assert_array_equal(out, got)
    assert calls == [True] * (3 * evaluations)


@pytest.mark.skipif(fused.AVAILABLE and fused.numba.config.NUMBA_NUM_THREADS < 2,
                    reason="numba runs on one thread here: no parallel compilation to compare")
def test_serial_and_parallel_compilations_agree_to_the_bit(rng):
    """A model on one thread, or on a grid of fewer than PARALLEL_POINTS a thread, runs the
    kernels' serial compilations; both compilations give the same tendency to the bit (every
    point's operations in the same order), for both models and the one-pass Nyquist removal."""
    shape = (96, 96)
    points = math.prod(shape)
    assert not fused.parallel(1, points) and fused.parallel(2, points)
    assert not fused.parallel(2, 2 * fused.PARALLEL_POINTS - 1)
    grid = inthydro.Grid(shape, 2 * math.pi)
    eos, tr = IdealGas(1.0, 1.4), TRANSPORT["all"]

    def models(threads):
        transforms = inthydro.fft.make_transforms(shape, "numpy", threads=threads)
        interp = inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.5),
                                      transforms=transforms)
        return (IntegralModel(interp, eos, tr), NavierStokesModel(grid, eos, tr,
                                                                  transforms=transforms))

    serial, parallel = models(1), models(2)
    y = _state(serial[0], shape, rng)
    for one, two in zip(serial, parallel):
        assert one.fused and two.fused
        kernels = [m._kernel[False] if isinstance(m, IntegralModel) else m._kernel
                   for m in (one, two)]
        assert [k["parallel"] for k in kernels] == [False, True]
        assert np.array_equal(one.rhs(y), two.rhs(y))
    a = rng.standard_normal((3,) + shape)
    one, two = fused.NyquistRemover(grid, 3, 1), fused.NyquistRemover(grid, 3, 2)
    assert not one.parallel and two.parallel
    assert np.array_equal(one(a.copy()), two(a.copy()))


def test_mode_products_are_the_numpy_ones(rng):
    """The exponential steppers' per-mode products (inthydro.exponential: f(L) z on the mode
    basis, set, added or subtracted, and the change of basis with its skipped, constant and
    per-mode entries) in one fused pass: the numpy loop's numbers to round-off (numpy's
    complex products use fused multiply-adds where the CPU has them, numba's do not)."""
    from inthydro.exponential import ModeOperator, _ChangeOfBasis

    shape, r, n = (7, 5), 3, 4

    def cplx(*s):
        return rng.standard_normal(s) + 1j * rng.standard_normal(s)

    op = ModeOperator(cplx(r, r, *shape), cplx(*shape))
    numpy_op = ModeOperator(op.block, op.scalar)
    numpy_op._kernel = None
    z, start = cplx(n, *shape), cplx(n, *shape)
    tmp = np.empty(shape, dtype=complex)
    for mode in ("set", "add", "sub"):
        got, want = start.copy(), start.copy()
        op.apply(z, got, tmp, mode)
        numpy_op.apply(z, want, tmp, mode)
        assert np.abs(got - want).max() <= 1e-14 * np.abs(want).max()
    matrix = rng.standard_normal(shape + (n, n))
    matrix[..., 0, 1] = 0.0                     # skipped
    matrix[..., 2, 0] = 0.5                     # a number
    matrix[..., 3, :] = 0.0                     # a row of zeros
    basis = _ChangeOfBasis(matrix)
    numpy_basis = _ChangeOfBasis(matrix)
    numpy_basis._kernel = None
    got, want = basis(z, cplx(n, *shape), tmp), numpy_basis(z, cplx(n, *shape), tmp)
    assert np.abs(got - want).max() <= 1e-14 * np.abs(want).max()
    assert not np.any(got[3])
    assert np.allclose(got, np.einsum("...ab,b...->a...", matrix, z), rtol=0, atol=1e-14)


def test_the_kernels_helpers_keep_them_cacheable(tmp_path):
    """A kernel built on the block and chunk helpers (:func:`fused.fill`, :func:`fused.axpy`)
    compiles into numba's disk cache: a helper reading numba's thread count inside a kernel
    (a dynamic global) had made every process compile every kernel anew (~35 s)."""
    import subprocess
    import sys

    code = ("import numpy as np\n"
            "from inthydro.models import fused\n"
            "y = np.ones((4, 40)); out = np.zeros((9, 40))\n"
            "fused.fill.serial(2, y, out, fused.Fields(rho=0, v=4, j=1, e=3, T=6), 1.5)\n"
            "fused.axpy(y, y, 2.0, y)\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    run = subprocess.run([sys.executable, "-W", "error::numba.NumbaWarning", "-c", code],
                         env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert list(tmp_path.rglob("*.nbi")), "numba cached nothing"


def test_importing_the_kernels_writes_nothing_into_the_environment():
    """No global state set at import: os.environ is as it was, and the workqueue threading layer
    (whose idle threads sleep) is chosen in numba's configuration, and runs the kernels."""
    import subprocess
    import sys

    code = ("import os; before = dict(os.environ)\n"
            "from inthydro.models import fused\n"
            "from inthydro.grid import Grid\n"
            "from inthydro.interpolant import Interpolant\n"
            "from inthydro.models.integral import IntegralModel\n"
            "from inthydro.fluid import IdealGas, Transport\n"
            "from inthydro.smoothing import kernel\n"
            "import numpy as np\n"
            "grid = Grid((128, 64))\n"
            "m = IntegralModel(Interpolant(grid, kernel('gaussian', 1.0)), IdealGas(1.0, 1.4),"
            " Transport(0.1, 0.1, 0.1))\n"
            "y = np.ones((m.state.size,) + grid.shape); y[-1] = 3.0; m.rhs(y)\n"
            "changed = sorted(k for k in set(os.environ) | set(before)"
            " if k.startswith(('NUMBA', 'INTHYDRO')) and os.environ.get(k) != before.get(k))\n"
            "print(changed, fused.numba.threading_layer())\n")
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA")}
    env["INTHYDRO_THREADS"] = "2"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["[]", "workqueue"], run.stdout


@pytest.mark.skipif(not fused.AVAILABLE, reason="numba is not installed")
def test_the_run_says_compiling_only_where_the_cache_is_empty(tmp_path, monkeypatch):
    """``inthydro run`` says 'compiling kernels (once)' only while numba's cache lacks the
    kernels (a first run after an install) — those beside models/fused.py and each model's own —
    else 'first step': a cached run compiles nothing."""
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(fused, "__file__", str(tmp_path / "fused.py"))
    assert not fused.cached()
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "other.f-1.py311.nbi").write_text("")
    assert not fused.cached()
    (tmp_path / "__pycache__" / "fused.fill_serial-272.py311.nbi").write_text("")
    assert not fused.cached()              # no model's own kernels yet
    (tmp_path / "integral" / "__pycache__").mkdir(parents=True)
    (tmp_path / "integral" / "__pycache__" / "fused.integral_assemble_serial-400.py311.nbi") \
        .write_text("")
    assert fused.cached()                  # the serial compilations count; one model's suffice
