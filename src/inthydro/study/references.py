"""What a study compares with: the references it knows, spectral resampling between grids, and
the exact linear solutions of the wave cases."""
from __future__ import annotations

import math

import numpy as np

from ..cases.initial import background
from .names import REFERENCES

#: the initial conditions with a closed-form linear solution
ANALYTIC = ("sound_wave", "shear_wave")


def check_reference(reference, case):
    """Refuse, before any run, a reference the case cannot have."""
    if reference not in REFERENCES:
        raise ValueError(f"reference={reference!r}: must be one of {', '.join(REFERENCES)}")
    if reference != "analytic":
        return
    ic, fc = case["initial"], case["fluid"]
    if ic["type"] not in ANALYTIC:
        raise ValueError(f"reference='analytic': no closed form for initial.type={ic['type']!r} "
                         f"({', '.join(ANALYTIC)})")
    if fc["eos"] != "ideal":
        raise ValueError(f"reference='analytic': needs fluid.eos='ideal', not {fc['eos']!r}")


def resample(y, shape):
    """Spectral resampling of a periodic state (components first) onto ``shape``: exact for a
    field without modes at or above the coarser grid's Nyquist wavenumber (dropped: it has no
    unique image on the other grid)."""
    src = y.shape[1:]
    if tuple(src) == tuple(shape):
        return y
    axes = tuple(range(1, len(shape) + 1))
    comps = range(y.shape[0])
    src_idx, dst_idx = [], []
    for n_src, n_dst in zip(src, shape):
        keep = (min(n_src, n_dst) - 1) // 2
        modes = list(range(0, keep + 1)) + list(range(-keep, 0))
        src_idx.append([m % n_src for m in modes])
        dst_idx.append([m % n_dst for m in modes])
    out = np.zeros((y.shape[0],) + tuple(shape), dtype=complex)
    out[np.ix_(comps, *dst_idx)] = np.fft.fftn(y, axes=axes)[np.ix_(comps, *src_idx)]
    return np.fft.ifftn(out, axes=axes).real * (math.prod(shape) / math.prod(src))


def analytic_state(case, model):
    """The exact linear Navier–Stokes–Fourier solution at ``t_end`` of a sound or shear wave (ideal
    gas; docs/theory/laws.md#linear-modes with ``k_eff = k``, η, ζ, κ at the background state)."""
    from ..models import linear

    check_reference("analytic", case)
    ic = case["initial"]
    eos, grid, tr = model.eos, model.grid, model.transport
    rho0, T0, _ = background(eos, ic)
    eta, zeta, kappa = (float(law(rho0, T0)) for law in (tr.eta_law, tr.zeta_law, tr.kappa_law))
    c = float(eos.sound_speed(rho0, T0))
    k = 2 * math.pi * ic["mode"] / grid.length[0]
    X = grid.mesh(sparse=False)[0]
    phase = np.exp(1j * k * X)
    t = case["time"]["t_end"]
    A = ic["amplitude"]
    v = np.zeros((grid.ndim,) + grid.shape)
    if ic["type"] == "sound_wave":
        amps = linear.evolve(k, t, [A * rho0, A * c, (eos.gamma - 1) * T0 * A], rho0=rho0, T0=T0,
                             gas_constant=eos.gas_constant, gamma=eos.gamma,
                             viscosity=eta, bulk_viscosity=zeta, conductivity=kappa)
        rho = rho0 + (amps[0] * phase).real
        v[0] = (amps[1] * phase).real
        T = T0 + (amps[2] * phase).real
    else:
        rho, T = np.full(grid.shape, rho0), np.full(grid.shape, T0)
        v[1] = A * c * math.exp(linear.transverse_rate(k, rho0, eta) * t) * np.cos(k * X)
    return model.conserved(rho, v, T)
