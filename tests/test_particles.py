"""Particles from a case and a snapshot's errors against a run (the API; the commands and the
file formats are in test_particle_commands.py and test_formats.py)."""
import math

import numpy as np
import pytest
import xarray as xr

from inthydro.cases import build, load
from inthydro.particles.compare import compare, weights_of
from inthydro.particles.initial import grid_dataset, lattice, particle_state

from test_cases import CASES

TG = str(CASES / "taylor_green_2d.toml")


def tg_run(*sets):
    case, _ = load(TG, ["grid.shape=[32, 24]", "grid.length=[1.0, 0.75]", "kernel.r0=0.05", *sets])
    return build(case)


def test_particles_sit_on_the_cell_centred_lattice_with_the_case_fields():
    run = tg_run()
    ps = particle_state(run, 0.05, smoothing_length=0.025)
    assert ps.sizes["particle"] == 20 * 15
    np.testing.assert_allclose(np.unique(ps.x), (np.arange(20) + 0.5) * 0.05, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.unique(ps.y), (np.arange(15) + 0.5) * 0.05, rtol=0, atol=1e-15)
    # the Taylor-Green closed form of cases/initial.py at the particles (U = amplitude)
    U, kx, ky = run.case["initial"]["amplitude"], 2 * math.pi, 2 * math.pi / 0.75
    x, y = ps.x.values, ps.y.values
    np.testing.assert_allclose(ps.vx, U * np.sin(kx * x) * np.cos(ky * y), rtol=0, atol=1e-14)
    np.testing.assert_allclose(ps.vy, -U * kx / ky * np.cos(kx * x) * np.sin(ky * y), rtol=0, atol=1e-14)
    rho, p, T = (ps[f].values for f in ("rho", "p", "T"))
    np.testing.assert_allclose(p, rho * T, rtol=1e-13)        # the case's ideal gas, R = 1
    np.testing.assert_allclose(ps.m, rho * 0.05**2, rtol=1e-15)
    assert (ps.h == 0.025).all() and ps.attrs["time"] == 0.0


def test_a_perturbed_layout_moves_each_coordinate_by_at_most_half_the_jitter():
    run = tg_run()
    a = particle_state(run, 0.05)
    b = particle_state(run, 0.05, "perturbed", jitter=0.4, seed=3)
    shift = np.stack([b.x - a.x, b.y - a.y])
    assert np.abs(shift).max() <= 0.2 * 0.05 and np.abs(shift).max() > 0.19 * 0.05
    again = particle_state(run, 0.05, "perturbed", jitter=0.4, seed=3)
    assert (again.x == b.x).all()                               # the seed fixes the layout
    assert not np.allclose(b.vx, a.vx)                          # sampled where they are


def test_bad_particle_layouts_are_named():
    run = tg_run()
    with pytest.raises(ValueError, match=r"^spacing=0.3: must divide the box length x: 1 \(L/spacing = 3.33333333\)$"):
        lattice(run.grid, 0.3)
    with pytest.raises(ValueError, match="^jitter=1.0: must be >= 0 and < 1"):
        particle_state(run, 0.05, "perturbed", jitter=1.0)
    with pytest.raises(ValueError, match="^jitter=0.1: needs layout='perturbed'"):
        particle_state(run, 0.05, jitter=0.1)
    with pytest.raises(ValueError, match="^layout='hex': must be one of lattice, perturbed"):
        particle_state(run, 0.05, "hex")
    with pytest.raises(ValueError, match=r"^layout='perturbed': needs a jitter > 0"):
        particle_state(run, 0.05, "perturbed")
    with pytest.raises(ValueError, match=r"^spacing=1e-06: 7.5e\+11 particles need about .* of memory"):
        particle_state(run, 1e-6)                                  # refused before any is made


def initial_frame(run):
    return grid_dataset(run.grid, run.model.fields(run.state))


def test_the_case_own_particles_compare_with_zero_error():
    run = tg_run()
    errors = compare(initial_frame(run), particle_state(run, 0.05, "perturbed", jitter=0.5))
    for key in ("l1", "l2", "linf", "rel_l1", "rel_l2", "rel_linf"):
        assert float(errors[key].max()) <= 1e-12, key
    assert list(errors.field.values) == ["rho", "vx", "vy", "p", "T"]
    assert float(errors.speed_l1) <= 1e-12 and float(errors.p_l1) <= 1e-12


def test_errors_and_the_sph_metrics_by_their_definitions(rng):
    """A snapshot off the reference by known amounts: each norm as written out here, and the
    PySPH Taylor-Green metrics as PySPH's examples/taylor_green.py computes them (equal weights)."""
    run = tg_run()
    frame = initial_frame(run)
    ps = particle_state(run, 0.05)
    n = ps.sizes["particle"]
    ref = {f: ps[f].values.copy() for f in ("vx", "vy", "p")}
    noisy = ps.copy()
    noisy["vx"] = ps.vx + 0.01 * rng.standard_normal(n)
    noisy["p"] = ps.p + 0.3 + 0.002 * rng.standard_normal(n)      # an offset the p metric ignores
    e = compare(frame, noisy, weight="count")
    d = noisy.vx.values - ref["vx"]
    i = list(e.field.values).index("vx")
    assert float(e.l1[i]) == pytest.approx(np.mean(np.abs(d)), rel=1e-12)
    assert float(e.l2[i]) == pytest.approx(np.sqrt(np.mean(d * d)), rel=1e-12)
    assert float(e.linf[i]) == pytest.approx(np.abs(d).max(), rel=1e-12)
    assert float(e.rel_l2[i]) == pytest.approx(np.sqrt(np.mean(d * d) / np.mean(ref["vx"] ** 2)), rel=1e-12)
    vmag, vmag_e = np.hypot(noisy.vx, noisy.vy).values, np.hypot(ref["vx"], ref["vy"])
    assert float(e.speed_l1) == pytest.approx(np.average(np.abs(vmag - vmag_e)) / np.average(vmag_e), rel=1e-12)
    assert float(e.speed_linf) == pytest.approx(abs(vmag.max() - vmag_e.max()) / vmag_e.max(), rel=1e-12)
    p, p_e = noisy.p.values - noisy.p.values.mean(), ref["p"] - ref["p"].mean()
    assert float(e.p_l1) == pytest.approx(np.average(np.abs(p - p_e)) / np.abs(p_e).max(), rel=1e-12)
    by_volume = compare(frame, noisy.assign(m=noisy.m * (1 + 0.5 * rng.random(n))))
    for key in ("speed_l1", "speed_linf", "p_l1"):      # PySPH's equal weights, whatever --weight
        assert float(by_volume[key]) == pytest.approx(float(e[key]), rel=1e-12), key
    assert float(by_volume.l1[i]) != pytest.approx(float(e.l1[i]), rel=1e-3)
    without_offset = compare(frame, noisy.assign(p=noisy.p - 0.3), weight="count")
    assert float(without_offset.p_l1) == pytest.approx(float(e.p_l1), rel=1e-9)
    assert float(e.l1[list(e.field.values).index("p")]) > 0.29        # the plain L1 sees it


def test_weights_volume_mass_and_count():
    ps = xr.Dataset({"m": ("particle", [1.0, 2.0, 1.0]), "rho": ("particle", [1.0, 1.0, 2.0])})
    np.testing.assert_allclose(weights_of(ps, "volume"), [1 / 3.5, 2 / 3.5, 0.5 / 3.5])
    np.testing.assert_allclose(weights_of(ps, "mass"), [0.25, 0.5, 0.25])
    np.testing.assert_allclose(weights_of(ps, "count"), [1 / 3] * 3)
    with pytest.raises(ValueError, match=r"^weight='volume': the snapshot has no m column; read one "
                                         r"of another name with --columns \(m=NAME\), or use weight='count'"):
        weights_of(ps.drop_vars("m"), "volume")
    with pytest.raises(ValueError, match="^weight='mas': must be one of volume, mass, count.*'mass'"):
        weights_of(ps, "mas")


def test_a_snapshot_the_run_cannot_be_compared_with_is_refused():
    run = tg_run()
    frame = initial_frame(run)
    ps = particle_state(run, 0.05)
    with pytest.raises(ValueError, match="^snapshot: none of the run's fields rho, vx, vy, p, T is a column"):
        compare(frame, ps[["x", "y", "m"]])
    bad = ps.copy()
    bad["vx"] = bad.vx.where(bad.id != 7)
    with pytest.raises(ValueError, match=r"^snapshot: 1 value\(s\) of vx not finite, the first at particle 7$"):
        compare(frame, bad)
    with pytest.raises(ValueError, match=r"^points: 3D positions \(x, y, z\) for a 2D run$"):
        compare(frame, ps.assign(z=ps.x * 0))
    with pytest.raises(ValueError, match="^time=1.0: outside the run's frames, t = 0 to 0$"):
        compare(frame, ps, 1.0)
