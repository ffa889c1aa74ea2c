"""GTVF in the SPH limit (:mod:`inthydro.models.sph.gtvf`, docs/theory/particles.md#gtvf): its
terms against PySPH's per-particle formulas of ``pysph.sph.wc.gtvf`` written out over every pair
of a grid, exact conservation, and the once-a-step density correction applied where PySPH
applies it."""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from inthydro import Grid, Interpolant, kernel
from inthydro.fluid import LinearEOS, Transport
from inthydro.integrators import classic_rk4
from inthydro.models.sph import SPHModel
from inthydro.simulation import Simulation, next_remap

from helpers import lattice_offsets, load_example, mass_momentum_drift, printed

C0, NU, PREF, TAU = 2.0, 0.07, 2.0, 0.05


def _gtvf(grid, ker, h, correction=0.0, pref=PREF, tau=TAU):
    return SPHModel(Interpolant(grid, ker), LinearEOS(1.0, C0), Transport(NU), 1.0,
                    pressure="symmetric", viscosity="laminar", density="gtvf", h=h,
                    background_pressure=pref, shift_time=tau, density_correction=correction)


def _fields(grid):
    X, Y = grid.mesh(sparse=False)
    sigma = 1.0 + 0.05 * np.cos(X) * np.cos(Y)
    rho = 1.0 + 0.04 * np.sin(Y + 0.3) + 0.03 * np.cos(X)
    v = 0.3 * np.stack([np.sin(X) * np.cos(Y) + 0.5 * np.cos(Y), 0.3 * np.sin(2 * X)])
    return sigma, rho, v


def _pysph_gtvf_direct(grid, ker, sigma, rho, v, *, h):
    """``pysph.sph.wc.gtvf``'s per-particle formulas written out over every pair of the grid's
    points as particles of mass 1 and number density σ (``Σ_j m_j → Σ_offsets ΔV σ_j``), the
    particles' ρ given: StateEquation ``p = c0²(ρ − 1)``, MomentumEquationPressureGradient with
    ``p0_i = min(10|p_i|, pref)`` and the kernel at ``0.5 h`` for the transport velocity's rate,
    MomentumEquationViscosity, MomentumEquationArtificialStress with ``ṽ = v + τ â``,
    ContinuityEquationGTVF and CorrectDensity.  Returns the force density ``σ a``, the flux
    ``σ ṽ``, the density rate and the corrected density."""
    dx = grid.spacing[0]
    half = kernel(ker.name, 0.5 * ker.r0)
    offsets = lattice_offsets(grid, 3 * h)
    roll = lambda A, ab: np.roll(A, ab, axis=(-2, -1))            # noqa: E731  (A at r − s)
    DW = lambda k, s, r: (-float(k.W(r, 2)) / r * s if r > 0 else np.zeros(2))  # noqa: E731
    p = C0 * C0 * (rho - 1.0)
    p0 = np.minimum(10 * np.abs(p), PREF)
    a_hat = np.zeros_like(v)
    for ab, s, r in offsets:
        a_hat += -p0 * dx * dx * roll(sigma, ab) / rho**2 * DW(half, s, r)[:, None, None]
    u_hat = v + TAU * a_hat
    B = v[:, None] * (u_hat - v)[None, :] / rho
    acc, rate = np.zeros_like(v), np.zeros_like(sigma)
    summed, normal = np.zeros_like(sigma), np.zeros_like(sigma)
    for ab, s, r in offsets:
        m = dx * dx * roll(sigma, ab)
        w = float(ker.f(r, 2))
        summed += m * w
        normal += m * w / roll(rho, ab)
        if r == 0:
            continue
        dw = DW(ker, s, r)
        rj, pj, vj, Bj, uj = (roll(X, ab) for X in (rho, p, v, B, u_hat))
        acc += -m * (p / rho**2 + pj / rj**2) * dw[:, None, None]
        eta = 4 * (NU * rho) * (NU * rj) / (NU * rho + NU * rj)
        acc += m / (rho * rj) * eta * float(s @ dw) / (r * r + 0.01 * h * h) * (v - vj)
        acc += m * np.einsum("ab...,b->a...", B + Bj, dw)
        rate += rho * m / rj * np.einsum("a...,a->...", u_hat - uj, dw)
    return sigma * acc, sigma * u_hat, rate, summed / np.minimum(1.0, normal)


def test_the_gtvf_terms_are_pysphs_formulas_summed_over_the_grid():
    """The model's force density, particle flux and density rate
    (``GeneralizedTransportVelocity.terms``) and its ``CorrectDensity`` against PySPH's
    per-particle formulas summed directly over every pair of a 32² grid's points
    (:func:`_pysph_gtvf_direct`): the same to 2e-6 of each term's largest value — the lattice
    sums of the quintic at h = 4Δx (and at h/2 for the transport velocity's rate) against the
    model's spectral convolutions and interpolants.  The state has ``f * (σ/ρ)`` on both sides of
    1 (the correction's switch taken and not), ``10|p|`` on both sides of p_ref, and an artificial
    stress above 1e-3 of the force."""
    N, L = 32, 2 * np.pi
    grid = Grid((N, N), (L, L))
    h = 4 * L / N
    ker = kernel("quintic-spline", 3 * h)
    model = _gtvf(grid, ker, h)
    sigma, rho, v = _fields(grid)
    y = np.concatenate([sigma[None], sigma * v, rho[None]])
    got = model.transport_velocity.terms(y)
    force, flux, rate, corrected = _pysph_gtvf_direct(grid, ker, sigma, rho, v, h=h)
    for name, want in (("force", force), ("flux", flux), ("density_rate", rate)):
        np.testing.assert_allclose(got[name], want, rtol=0, atol=2e-6 * np.abs(want).max())
    np.testing.assert_allclose(model.transport_velocity.correct(y)[3], corrected, rtol=0,
                               atol=2e-6 * np.abs(corrected).max())
    normal = model.interp.inverse(model.conv.smoothing
                                  * model.interp.forward((sigma / rho)[None]))[0]
    assert normal.min() < 0.99 and normal.max() > 1.01
    p = C0 * C0 * (rho - 1.0)
    assert (10 * np.abs(p)).min() < PREF < (10 * np.abs(p)).max()
    stress = force - _gtvf(grid, ker, h, tau=0.0).transport_velocity.terms(y)["force"]
    assert np.abs(stress).max() > 1e-3 * np.abs(force).max()


def test_gtvf_conserves_mass_and_momentum_to_round_off():
    """``∫σ`` and ``∫j`` to 1e-13 of ``∫|σ|``, ``∫|j|`` over ten rk4 steps of the GTVF limit (every
    force a pair ``X I[Y] + I[XY]`` of one interpolant, the viscosity an antisymmetric pair sum);
    the density correction changes ρ only."""
    grid = Grid((20, 18), (2 * np.pi, 2 * np.pi))
    model = _gtvf(grid, kernel("quintic-spline", 1.3), 1.3 / 3, correction=0.01)
    sigma, rho, v = _fields(grid)
    y = model.project(np.concatenate([sigma[None], sigma * v, rho[None]]))
    drift = mass_momentum_drift(model, y, 0.005)
    assert drift.max() <= 1e-13
    after = model.remap(y)
    np.testing.assert_array_equal(after[:3], y[:3])
    assert np.abs(after[3] - y[3]).max() > 1e-3


def test_a_run_corrects_the_density_at_every_multiple_of_the_interval_and_only_there():
    """With ``density_correction = Δ`` a run lands on every ``nΔ`` and remaps there: the run to
    ``2.5Δ`` with a fixed step of ``Δ/2`` equals five rk4 steps with the correction applied after
    the second and the fourth (to round-off: a landing step is the rest of the interval, equal
    to Δ/2 to round-off); output times between the multiples add landings, not
    corrections; a uniform state is a fixed point of the correction."""
    grid = Grid((16, 16), (2 * np.pi, 2 * np.pi))
    every = 0.02
    model = _gtvf(grid, kernel("quintic-spline", 1.5), 0.5, correction=every)
    sigma, rho, v = _fields(grid)
    y0 = model.project(np.concatenate([sigma[None], sigma * v, rho[None]]))
    sim = Simulation(model, "rk4", dt=every / 2)
    got, steps = sim.advance(y0, 0.0, 2.5 * every)
    step = classic_rk4(model.rhs, every / 2)
    want = y0
    for n in range(5):
        want = step(want)
        if n in (1, 3):
            want = model.remap(want)
    assert steps == 5
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)
    # an output time at 0.7Δ splits the first interval: the correction still comes at Δ only
    sim = Simulation(model, "rk4", dt=every)
    a, _ = sim.advance(y0, 0.0, 0.7 * every)
    a, _ = sim.advance(a, 0.7 * every, every)
    b = model.remap(classic_rk4(model.rhs, 0.3 * every)(classic_rk4(model.rhs, 0.7 * every)(y0)))
    np.testing.assert_allclose(a, b, rtol=1e-14, atol=0)
    uniform = np.concatenate([np.full((1, 16, 16), 1.3), np.zeros((2, 16, 16)),
                              np.full((1, 16, 16), 1.3)])
    np.testing.assert_allclose(model.remap(uniform), uniform, rtol=1e-15)
    assert next_remap(0.0, every) == every and next_remap(every, every) == 2 * every
    assert next_remap(3 * every, every) == 4 * every and next_remap(0.5 * every, every) == every


@pytest.mark.parametrize("forms, message", [
    ({"pressure": "adami", "viscosity": "adami"}, "density='gtvf': GTVF's forms need"),
    ({"xsph": 0.5}, "density='gtvf': GTVF's forms need"),
    ({"density": "continuity", "background_pressure": 0.0, "shift_time": 0.0},
     "density_correction=0.01: GTVF's density correction needs density='gtvf'")])
def test_forms_that_are_not_gtvfs_are_refused(forms, message):
    """GTVF's density goes with its own forms (symmetric pressure, laminar viscosity or none,
    no XSPH), and its correction with its density: otherwise one ``ValueError`` naming the key."""
    grid = Grid((16, 16), (2 * np.pi, 2 * np.pi))
    options = dict(pressure="symmetric", viscosity="laminar", density="gtvf", h=0.5,
                   background_pressure=PREF, shift_time=TAU, density_correction=0.01)
    options.update(forms)
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        SPHModel(Interpolant(grid, kernel("quintic-spline", 1.5)), LinearEOS(1.0, C0),
                 Transport(NU), 1.0, **options)


# ---- PySPH's own GTVF runs against the limit (examples/pysph_schemes.py, docs/particles.md §6) ----
REPO = Path(__file__).resolve().parent.parent
NUMBER = re.compile(r"-?\d+\.\d+(?:e[-+]\d+)?")


def _example():
    return load_example("pysph_schemes")


def _gtvf_rows():
    rows = json.loads((REPO / "examples" / "records" / "pysph_schemes.json").read_text())
    return {(r["particles_per_side"], r["dt_factor"]): r for r in rows if r["scheme"] == "gtvf"}


def test_the_recorded_gtvf_runs_follow_the_limit_of_their_own_dt():
    """The record of PySPH's GTVF (its Taylor–Green example at h = 1/16, Δp = h/1.5 … h/3, dt0 …
    dt0/8): at every dt the particle error falls as Δp shrinks, from h/2 on below a quarter of the
    smoothing error; the smoothing error and PySPH's own error against navier-stokes at h/3 grow
    at every halving of dt; the limits at dt0 and dt0/8 differ (in their distance to
    navier-stokes) by more than eight times the h/3 particle error of either; the h/3 error halves
    from dt0 to dt0/2 (1.7–2.3: first order) and is larger at dt0/4 and dt0/8 than at dt0/2;
    docs/particles.md's GTVF prose quotes the record's numbers."""
    rows = _gtvf_rows()
    factors = (1.0, 0.5, 0.25, 0.125)
    assert set(rows) == {(n, f) for n in (16, 24, 32, 48) for f in factors}
    for f in factors:
        e = [rows[n, f]["particle"] for n in (24, 32, 48)]
        assert e[0] > e[1] > e[2], (f, e)
        for n in (32, 48):
            assert rows[n, f]["particle"] < rows[n, f]["smoothing"] / 4
    smoothing = [rows[48, f]["smoothing"] for f in factors]
    total = [rows[48, f]["total"] for f in factors]
    assert all(a < b for a, b in zip(smoothing, smoothing[1:])), smoothing
    assert all(a < b for a, b in zip(total, total[1:])), total
    assert smoothing[-1] - smoothing[0] > 8 * max(rows[48, 1.0]["particle"],
                                                  rows[48, 0.125]["particle"])
    floor = [rows[48, f]["particle"] for f in factors]
    assert 1.7 < floor[0] / floor[1] < 2.3
    assert floor[2] > floor[1] and floor[3] > floor[1]
    text = (REPO / "docs" / "particles.md").read_text()
    prose = re.search(r"<!-- gtvf-numbers -->(.*?)<!-- /gtvf-numbers -->", text, re.S)[1]
    values = [r[k] for r in rows.values() for k in ("particle", "smoothing", "total")]
    shown = [n for n in NUMBER.findall(prose) if "e" in n]
    assert len(shown) == 18
    for number in shown:
        assert any(printed(v, number) for v in values), number


def _limits():
    return json.loads((REPO / "examples" / "records" / "pysph_gtvf_limits.json").read_text())


def test_gtvfs_limit_moves_away_from_navier_stokes_at_every_halving_of_dt():
    """The record of the limit alone at dt0 … dt0/32 (``--gtvf-limits``): its distance to
    navier-stokes grows at every halving; every halving after the first moves it by more than the
    first did (no sign of convergence as dt → 0); the largest gap between the carried and the
    particles' density at dt0/32 is more than twice that at dt0; what moves it is the correction:
    dt0/8's correction alone moves the dt0 limit more than ten times as far as dt0/8's shift
    alone; docs/particles.md prints the record's table."""
    record = _limits()
    rows = record["rows"]
    assert [r["dt_factor"] for r in rows] == [2.0 ** -k for k in range(6)]
    ns = [r["navier_stokes"] for r in rows]
    assert all(a < b for a, b in zip(ns, ns[1:])), ns
    moves = [r["previous"] for r in rows[1:]]
    assert all(m > moves[0] for m in moves[1:]), moves
    assert rows[-1]["density_gap"] > 2 * rows[0]["density_gap"]
    assert record["parts"]["correction"] > 10 * record["parts"]["shift"]
    text = (REPO / "docs" / "particles.md").read_text()
    printed = _example().format_limits(record)
    start = text.index(printed.splitlines()[0])
    assert text[start:text.index("```", start)].strip() == printed.strip()


def test_the_first_recorded_limit_is_what_this_code_computes(tmp_path):
    """The dt0 entry of the limits' record, recomputed here (the shipped case at t = 0.1 and its
    navier-stokes reference), to 1e-9."""
    got = _example().gtvf_limits(tmp_path, halvings=0, parts=False)["rows"][0]
    want = _limits()["rows"][0]
    assert got["navier_stokes"] == pytest.approx(want["navier_stokes"], rel=1e-9)
    assert got["density_gap"] == pytest.approx(want["density_gap"], rel=1e-9)
