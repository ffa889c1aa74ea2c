"""Kernel conventions of the particle codes (docs/theory/interpolant.md#kernels): for each code,
kernel and dimension, our kernel at r0 = c·h against the code's own published formula, the code's
normalisation by independent quadrature (or its exact deviation), and the case keys
kernel.convention and kernel.h."""
import math
import warnings

import netCDF4
import numpy as np
import pytest
from scipy import integrate, special

import inthydro
from inthydro.cases import build, resolve as resolve_case
from inthydro.cli import main
from inthydro.smoothing import conventions, sphere_measure
from inthydro.smoothing.conventions import CONVENTIONS, resolve, smoothing_length, table

from test_cases import CASES

H = 0.37   # not 1, so that the h scaling is exercised
CODES = [c for c in CONVENTIONS if c != "inthydro"]
CASES_ = [(conv, e, d) for conv in CODES for e in table(conv) for d in e.dims]
IDS = [f"{conv}-{e.names[0]}-{d}D" for conv, e, d in CASES_]


def extent(e):
    """Where the code's kernel ends, in units of h: its cutoff, else our support (r0 = c h)."""
    return e.cutoff if e.cutoff is not None else e.factor


def code_integral(e, d):
    """∫ W_code d^d r = S_d ∫ W_code r^{d-1} dr by adaptive quadrature, split at every
    integer q = r/h (the splines' knots) up to the kernel's end."""
    edges = np.arange(0.0, extent(e) + 1e-12, 0.25) * H
    total = 0.0
    with warnings.catch_warnings():
        # polynomials and a gaussian on short pieces: the 21-point Kronrod rule is exact or at
        # round-off on the first pass, where QUADPACK can only warn that it cannot tell
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        for a, b in zip(edges[:-1], edges[1:]):
            total += integrate.quad(lambda r: float(e.W(r, H, d)) * r ** (d - 1), a, b,
                                    epsabs=1e-15, epsrel=1e-14, limit=200)[0]
    return sphere_measure(d) * total


@pytest.mark.parametrize("conv,e,d", CASES_, ids=IDS)
def test_our_kernel_is_the_codes_formula(conv, e, d):
    name, r0 = resolve(conv, e.names[0], H, d)
    assert name == e.kernel and r0 == e.factor * H
    ours = inthydro.kernel(name, r0)
    r = extent(e) * H * np.array([0.15, 0.6, 0.95])   # 0.3h, 1.2h, 1.9h for a 2h support
    code = e.W(r, H, d)
    np.testing.assert_allclose(code, e.scale_in(d) * ours.f(r, d), rtol=1e-13, atol=0)
    assert np.all(code > 0)
    beyond = extent(e) * H * 1.02
    assert e.W(beyond, H, d) == 0.0
    if e.cutoff is not None:    # truncated where ours is not: the difference is all of f there
        assert ours.support is None and ours.f(beyond, d) > 0
    if e.dW is not None:        # the code's own derivative, where it computes one apart
        np.testing.assert_allclose(-e.dW(r, H, d), e.scale_in(d) * ours.W(r, d), rtol=1e-13)


@pytest.mark.parametrize("conv,e,d", CASES_, ids=IDS)
def test_the_codes_normalisation_by_quadrature(conv, e, d):
    assert code_integral(e, d) == pytest.approx(e.integral_in(d), rel=1e-12, abs=0)


# the deviations, in closed form from each code's constants (not from the table)
DEVIATIONS = {
    ("pysph", "Gaussian", 1): math.erf(3.0),             # the gaussian's mass inside 3h
    ("pysph", "Gaussian", 2): 1 - math.exp(-9.0),
    ("pysph", "Gaussian", 3): math.erf(3.0) - 6 / math.sqrt(math.pi) * math.exp(-9.0),
    ("dualsphysics", "Wendland", 2): 0.557 * 4 * math.pi / 7,
    ("dualsphysics", "Wendland", 3): 0.41778 * 16 * math.pi / 21,
}


def test_the_deviations_are_the_codes_constants():
    found = {(conv, e.names[0], d): e.integral_in(d) for conv, e, d in CASES_
             if e.integral_in(d) != 1.0}
    assert set(found) == set(DEVIATIONS)
    for key, value in DEVIATIONS.items():
        assert found[key] == pytest.approx(value, rel=1e-14), key
    assert 1 - found["pysph", "Gaussian", 2] == pytest.approx(1.2341e-4, rel=1e-4)
    # the deficits docs/theory/interpolant.md#kernels prints
    assert f"{1 - found['dualsphysics', 'Wendland', 2]:.1e}" == "7.6e-05"
    assert f"{1 - found['dualsphysics', 'Wendland', 3]:.1e}" == "4.1e-06"


def test_sphinxsys_1d_wendland_is_not_ours_and_is_refused():
    """SPHinXsys keeps the 3D Wendland profile (1 - q/2)^4 (1 + 2q) in 1D: normalised there
    (3/4h), but not our 1D wendland-c2, (1 - q)^3 (1 + 3q), nor any kernel of ours."""
    (wend,) = [e for e in table("sphinxsys") if e.kernel == "wendland-c2"]
    edges = np.linspace(0.0, 2 * H, 9)
    norm = 2 * sum(integrate.quad(lambda r: float(wend.W(r, H, 1)), a, b, epsabs=1e-15)[0]
                   for a, b in zip(edges[:-1], edges[1:]))
    assert norm == pytest.approx(1.0, rel=1e-13)
    r = np.array([0.3, 1.2, 1.9]) * H
    ratio = wend.W(r, H, 1) / inthydro.kernel("wendland-c2", 2 * H).f(r, 1)
    assert np.ptp(ratio) > 0.1
    with pytest.raises(ValueError, match=r"^kernel.name='KernelWendlandC2': kernel.convention="
                                         r"'sphinxsys' maps it in 2, 3D only, not in 1D \(its 1D"):
        resolve("sphinxsys", "KernelWendlandC2", H, 1)


@pytest.mark.parametrize("conv,name,d", [
    ("pysph", "WendlandQuintic", 1), ("pysph", "WendlandQuinticC2_1D", 2),
    ("dualsphysics", "Wendland", 1), ("dualsphysics", "cubic-spline", 1),
    ("lammps-sdpd", "Lucy", 1), ("sphinxsys", "wendland-c2", 1)])
def test_a_dimension_the_code_lacks_is_an_error(conv, name, d):
    with pytest.raises(ValueError, match=rf"^kernel.name='{name}': .* not in {d}D"):
        resolve(conv, name, H, d)


def test_names_ours_or_the_codes_any_case_and_the_inverse():
    assert resolve("pysph", "wendlandquintic", 0.05, 2) == ("wendland-c2", 0.1)
    assert resolve("pysph", "wendland-c2", 0.05, 1) == ("wendland-c2", 0.1)   # the C2_1D class
    assert resolve("dualsphysics", "cubic", 0.05) == ("cubic-spline", 0.1)
    assert resolve("sphinxsys", "Wendland2CKernel", 0.05, 3) == ("wendland-c2", 0.1)
    assert resolve("lammps-sdpd", "LUCY", 0.05, 3) == ("lucy", 0.05)
    assert resolve("pysph", "QuinticSpline", 0.05, 1) == ("quintic-spline", 0.05 * 3)
    assert resolve("pysph", "Gaussian", 0.05) == ("gaussian", 0.05)
    for name in inthydro.kernels():   # inthydro: the identity
        assert resolve("inthydro", name, 0.05) == (name, 0.05)
    for conv, e, d in CASES_:
        name, r0 = resolve(conv, e.names[-1], H, d)
        assert smoothing_length(conv, name, r0, d) == pytest.approx(H, rel=1e-15)
        assert smoothing_length(conv, e.names[0], r0, d) == pytest.approx(H, rel=1e-15)


@pytest.mark.parametrize("call,message", [
    (lambda: resolve("pyspf", "Gaussian", 1.0), r"kernel.convention='pyspf': must be one of "
                                                r"inthydro, pysph, .* \(did you mean 'pysph'\?\)"),
    (lambda: resolve("pysph", "WendlandQuintc", 1.0),
     r"kernel.name='WendlandQuintc': not a kernel of kernel.convention='pysph', which has "
     r"CubicSpline, .*\(did you mean 'WendlandQuintic'\?\)"),
    (lambda: resolve("inthydro", "gausian", 1.0), r"kernel.name='gausian': must be one of exponential"),
    (lambda: resolve("lammps-sdpd", "CubicSpline", 1.0), r"kernel.name='CubicSpline': not a kernel"),
    (lambda: resolve("pysph", "Gaussian", -1.0), r"kernel.h=-1.0: must be a finite number > 0"),
    (lambda: smoothing_length("pysph", "Gaussian", 0.0), r"kernel.r0=0.0: must be"),
])
def test_bad_names_are_one_line_errors(call, message):
    with pytest.raises(ValueError, match="^" + message) as info:
        call()
    assert "\n" not in str(info.value)


def test_the_documented_table_is_the_tables():
    text = conventions.describe()
    rows = {(line[:14].strip(), line[14:51].split(" | ")[0].strip()): line
            for line in text.splitlines()[2:] if not line.startswith("(")}
    assert len(rows) == sum(len(table(c)) for c in CODES)
    assert rows["pysph", "QuinticSpline"].endswith("1, 1, 1")
    assert "0.999977910, 0.999876590, 0.999560150" in rows["pysph", "Gaussian"]
    assert "0.999924062, 0.999995870" in rows["dualsphysics", "Wendland"]


# ---- case keys -----------------------------------------------------------------------------------
def _case(**kernel):
    return {"grid": {"shape": [16, 16], "length": [1.0]}, "kernel": kernel,
            "initial": {"type": "taylor_green"}, "time": {"t_end": 0.01, "dt": 0.005}}


def test_a_pysph_case_builds_with_the_mapped_kernel_and_r0():
    case = resolve_case(_case(convention="pysph", name="WendlandQuintic", h=0.05))
    assert "r0" not in case["kernel"]
    run = build(case)
    ker = run.model.interp.kernel
    assert ker.name == "wendland-c2" and ker.r0 == 0.1
    assert case["kernel"] == {"name": "WendlandQuintic", "convention": "pysph", "h": 0.05,
                              "r0": 0.1, "quadrature": "continuum", "weight": "volume"}
    # the recorded case, both h and the r0 it gives, resolves again to the same kernel
    again = resolve_case({s: dict(v) for s, v in case.items()})
    assert again["kernel"] == case["kernel"]


@pytest.mark.parametrize("kernel,message", [
    ({"convention": "pysph", "name": "WendlandQuintic", "r0": 0.1},
     "kernel.r0=0.1: kernel.convention='pysph' takes kernel.h, the code's smoothing length"),
    ({"convention": "pysph", "name": "WendlandQuintic", "h": 0.05, "r0": 0.2},
     r"kernel.r0=0.2, kernel.h=0.05: give one of them, not both \(h gives r0 = 0.1\)"),
    ({"convention": "pysph", "name": "WendlandQuintic", "h": -0.05}, "kernel.h=-0.05: must be > 0"),
    ({"convention": "pysph", "name": "Wendland", "h": 0.05}, "kernel.name='Wendland': not a kernel"),
    ({"convention": "sph", "name": "Gaussian", "h": 0.05}, "kernel.convention='sph': must be one of"),
    ({"convention": "lammps-sdpd", "name": "Lucy", "h": 0.05}, None),   # fine in 2D
])
def test_bad_kernel_keys_are_one_line_errors(kernel, message):
    if message is None:
        assert resolve_case(_case(**kernel))["kernel"]["name"] == "Lucy"
        return
    with pytest.raises(ValueError, match="^" + message) as info:
        resolve_case(_case(**kernel))
    assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match=r"^kernel.name='WendlandQuintic': .*not in 1D"):
        resolve_case({**_case(convention="pysph", name="WendlandQuintic", h=0.05),
                      "grid": {"shape": [16]}})


def test_h_on_the_command_line_records_r0_and_restarts(tmp_path, capsys):
    """``--set kernel.h`` replaces the file's r0 (as dt replaces cfl); the output records h,
    the convention and the r0 used, and a restart of that run continues it."""
    out = tmp_path / "pysph.nc"
    small = ["run", str(CASES / "taylor_green_2d.toml"), "--quiet", "--set", "grid.shape=[24, 24]",
             "--set", "kernel.convention=pysph", "--set", "kernel.name=CubicSpline",
             "--set", "kernel.h=0.1", "--set", "output.every=0.1"]
    assert main([*small, "--out", str(out), "--set", "time.t_end=0.2"]) == 0
    with netCDF4.Dataset(out) as ds:
        assert (ds.kernel_convention, ds.kernel_name, ds.kernel_h, ds.kernel_r0) == \
            ("pysph", "CubicSpline", 0.1, 0.2)
    assert main([*small, "--restart", str(out), "--set", "time.t_end=0.3"]) == 0
    with netCDF4.Dataset(out) as ds:
        assert list(ds["time"][:]) == pytest.approx([0.0, 0.1, 0.2, 0.3]) and ds.kernel_r0 == 0.2
    # the same r0 given as our r0 is another case: the restart names the key that differs
    ours = [*small[:5], "--set", "kernel.name=cubic-spline", "--set", "kernel.r0=0.2",
            "--set", "output.every=0.1"]
    assert main([*ours, "--restart", str(out), "--set", "time.t_end=0.4"]) == 2
    assert "kernel.name='cubic-spline': differs from the restart file's 'CubicSpline'" in \
        capsys.readouterr().err


def test_a_study_states_the_cases_kernel_in_our_terms():
    """A convergence study sweeps our r0 and our kernels: a case written in a code's convention
    is restated as ours before the sweep (the same kernel, the same r0)."""
    from inthydro.study.sweep import _in_our_terms
    for given in ({"name": "WendlandQuintic", "convention": "pysph", "h": 0.05},
                  {"name": "WendlandQuintic", "convention": "pysph", "h": 0.05, "r0": 0.1}):
        kc = dict(given, quadrature="continuum")
        _in_our_terms(kc, 2)
        assert kc == {"name": "wendland-c2", "convention": "inthydro", "r0": 0.1,
                      "quadrature": "continuum"}
    kc = {"name": "gaussian", "convention": "inthydro", "r0": 0.2}
    _in_our_terms(kc, 2)
    assert kc == {"name": "gaussian", "convention": "inthydro", "r0": 0.2}
