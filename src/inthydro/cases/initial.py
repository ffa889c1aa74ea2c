"""Named initial conditions: ``(ρ, v, T)`` on a grid from the ``[initial]`` section.

Each takes ``(grid, eos, p)`` with ``p`` the resolved ``[initial]`` dictionary.  The background
is ``ρ0 = density`` and ``T0 = temperature``, or, when ``pressure`` is given, the ``T0`` with
``P(ρ0, T0) = pressure`` — for a barotropic equation of state (``P(ρ)`` alone: Tait, linear,
or any held at T0 by an isothermal model) the ``ρ0`` with ``P(ρ0) = pressure`` instead.  Wave cases take ``amplitude`` as the relative size of the
perturbation (of ρ, or of v in units of the sound speed).
"""
from __future__ import annotations

import math

import numpy as np

INITIAL = {}


def initial_condition(name):
    """Register the decorated function as the initial condition ``[initial] type = name``."""
    def deco(fn):
        INITIAL[name] = fn
        return fn
    return deco


def solve_temperature(eos, rho, p, T_guess=1.0):
    """``T`` with ``P(ρ, T) = p`` (Newton; one step when P is linear in T)."""
    T = np.full(np.broadcast(rho, p).shape, float(T_guess))
    for _ in range(50):
        dT = (eos.pressure(rho, T) - p) / eos.dP_dT(rho, T)
        T = T - dT
        if np.all(np.abs(dT) <= 1e-14 * np.abs(T)):
            break
    return T


def solve_density(eos, p, T, rho_guess):
    """``ρ`` with ``P(ρ, T) = p`` (Newton from ``rho_guess``)."""
    rho = np.broadcast_to(np.asarray(rho_guess, dtype=float), np.shape(T)).copy()
    for _ in range(100):
        h = 1e-6 * rho
        dP = (eos.pressure(rho + h, T) - eos.pressure(rho - h, T)) / (2 * h)
        step = (eos.pressure(rho, T) - p) / dP
        rho = rho - step
        if np.all(np.abs(step) <= 1e-14 * np.abs(rho)):
            break
    return rho


def background(eos, p):
    """``(ρ0, T0, p0)`` of the ``[initial]`` section."""
    rho0 = p["density"]
    if "pressure" in p and eos.barotropic:
        T0 = p["temperature"]
        return float(solve_density(eos, p["pressure"], T0, rho0)), T0, p["pressure"]
    if "pressure" in p:
        T0 = float(solve_temperature(eos, rho0, p["pressure"], p["temperature"]))
        return rho0, T0, p["pressure"]
    T0 = p["temperature"]
    return rho0, T0, float(eos.pressure(rho0, T0))


def _uniform(grid, rho0, T0):
    shape = grid.local_shape      # this process's block of the grid
    return np.full(shape, rho0), np.zeros((grid.ndim,) + shape), np.full(shape, T0)


def _phase(grid, p):
    X = grid.mesh(sparse=False)[0]
    return 2 * math.pi * p["mode"] / grid.length[0] * X


@initial_condition("uniform")
def uniform(grid, eos, p):
    """Fluid at rest, ``ρ0, T0`` everywhere."""
    rho0, T0, _ = background(eos, p)
    return _uniform(grid, rho0, T0)


@initial_condition("sound_wave")
def sound_wave(grid, eos, p):
    """A right-running adiabatic sound wave along x with ``mode`` wavelengths in the box:
    ``δρ = A ρ0 cos kx``, ``δv_x = A c cos kx``, ``δT = T0 (∂P/∂T)_ρ δρ / (ρ0² c_v)``
    (the isentrope, ``(∂T/∂ρ)_s = T (∂P/∂T)_ρ / (ρ² c_v)``); ``c`` is the adiabatic sound speed."""
    rho0, T0, _ = background(eos, p)
    rho, v, T = _uniform(grid, rho0, T0)
    wave = p["amplitude"] * np.cos(_phase(grid, p))
    rho += rho0 * wave
    v[0] += eos.sound_speed(rho0, T0) * wave
    T += T0 * eos.dP_dT(rho0, T0) / (rho0**2 * eos.cv) * rho0 * wave
    return rho, v, T


@initial_condition("shear_wave")
def shear_wave(grid, eos, p):
    """A transverse velocity wave ``v_y = A c cos kx`` (``mode`` wavelengths along x), uniform ρ0,
    T0: it decays viscously, ``exp(-η k_eff² t / ρ0)`` (docs/theory/laws.md#linear-modes).  Needs d
    >= 2."""
    if grid.ndim < 2:
        raise ValueError(f"initial.type='shear_wave': needs a 2D or 3D grid, got shape {grid.shape}")
    rho0, T0, _ = background(eos, p)
    rho, v, T = _uniform(grid, rho0, T0)
    v[1] += p["amplitude"] * eos.sound_speed(rho0, T0) * np.cos(_phase(grid, p))
    return rho, v, T


@initial_condition("taylor_green")
def taylor_green(grid, eos, p):
    """The Taylor–Green vortex, one cell per box length on each axis (``k_a = 2π/L_a``,
    ``U = amplitude``): 2D ``v = U (sin k_x x cos k_y y, -(k_x/k_y) cos k_x x sin k_y y)``,
    ``p = p0 + ρ0U²/4 (cos 2k_x x + (k_x/k_y)² cos 2k_y y)``, a steady solution of the
    incompressible Euler equations; 3D ``v = U (sin k_x x cos k_y y cos k_z z,
    -(k_x/k_y) cos k_x x sin k_y y cos k_z z, 0)`` with the pressure that solves the incompressible
    Poisson equation ``∇²p = -ρ0 ∂_a v_b ∂_b v_a``,
    ``p = p0 + ρ0U²k_x²/8 [cos 2k_x x/k_x² + cos 2k_y y/k_y² + (cos 2k_x x/(k_x²+k_z²) +
    cos 2k_y y/(k_y²+k_z²)) cos 2k_z z]`` (in a box of 2π: ``p0 + ρ0U²/16 (cos 2x + cos 2y)
    (cos 2z + 2)``); ``ρ = ρ0`` and T from ``P(ρ0, T) = p`` — for a barotropic equation of
    state ``T = T0`` and ρ from ``P(ρ) = p``.

    ``shift`` (box fractions, one per axis or one for all) moves the vortex: the fields are those
    above at ``x − shift·L``; ``shift = 0.25`` is PySPH's example vortex,
    ``u = −U cos 2πx sin 2πy``.  ``uniform_density = true`` starts at ``ρ = ρ0``, ``T = T0``
    everywhere, without the vortex's pressure, as weakly compressible SPH codes start it (their
    equation of state gives ``P(ρ0)``)."""
    if grid.ndim not in (2, 3):
        raise ValueError(f"initial.type='taylor_green': needs a 2D or 3D grid, got shape {grid.shape}")
    rho0, T0, p0 = background(eos, p)
    U = np.float64(p["amplitude"])
    k = [2 * math.pi / L for L in grid.length]
    x = [kk * (X - s * L) for kk, X, s, L in
         zip(k, grid.mesh(sparse=False), _per_axis("shift", p.get("shift", [0.0]), grid.ndim), grid.length)]
    rho = np.full(grid.local_shape, rho0)
    v = np.zeros((grid.ndim,) + grid.local_shape)
    ratio = k[0] / k[1]
    if grid.ndim == 2:
        v[0] = U * np.sin(x[0]) * np.cos(x[1])
        v[1] = -U * ratio * np.cos(x[0]) * np.sin(x[1])
        pressure = p0 + rho0 * U**2 / 4 * (np.cos(2 * x[0]) + ratio**2 * np.cos(2 * x[1]))
    else:
        v[0] = U * np.sin(x[0]) * np.cos(x[1]) * np.cos(x[2])
        v[1] = -U * ratio * np.cos(x[0]) * np.sin(x[1]) * np.cos(x[2])
        kx2, ky2, kz2 = (kk * kk for kk in k)
        pressure = p0 + rho0 * U**2 * kx2 / 8 * (
            np.cos(2 * x[0]) / kx2 + np.cos(2 * x[1]) / ky2
            + (np.cos(2 * x[0]) / (kx2 + kz2) + np.cos(2 * x[1]) / (ky2 + kz2)) * np.cos(2 * x[2]))
    if p.get("uniform_density", False):
        return rho, v, np.full(grid.local_shape, T0)
    if eos.barotropic:
        T = np.full(grid.local_shape, T0)
        return solve_density(eos, pressure, T, rho), v, T
    return rho, v, solve_temperature(eos, rho, pressure, T0)


def _per_axis(key, values, ndim):
    """One value per axis from one value or a list of ``ndim``, else refused naming the key."""
    values = list(values)
    if len(values) == 1:
        return values * ndim
    if len(values) != ndim:
        raise ValueError(f"initial.{key}={values!r}: give one value or {ndim} (one per axis)")
    return values


@initial_condition("heat_pulse")
def heat_pulse(grid, eos, p):
    """A hot spot at the box centre in pressure equilibrium, at rest:
    ``T = T0 (1 + A b(r))`` with the smooth periodic bump
    ``b = exp(-Σ_a (L_a/π)² sin²(π (x_a - c_a)/L_a) / (2 w²))`` (``w = width``; a Gaussian of width
    w near the centre), and ``ρ`` from ``P(ρ, T) = p0``."""
    rho0, T0, p0 = background(eos, p)
    X = grid.mesh(sparse=False)
    q = sum((L / math.pi) ** 2 * np.sin(math.pi * (x - L / 2) / L) ** 2
            for x, L in zip(X, grid.length))
    T = T0 * (1.0 + p["amplitude"] * np.exp(-q / (2 * p["width"] ** 2)))
    rho = solve_density(eos, p0, T, rho0)
    return rho, np.zeros((grid.ndim,) + grid.local_shape), T


@initial_condition("kelvin_helmholtz")
def kelvin_helmholtz(grid, eos, p):
    """Two periodic shear layers at y = L/4 and 3L/4:
    ``v_x = U [tanh((y - L/4)/δ) - tanh((y - 3L/4)/δ) - 1]`` (``U = velocity``,
    ``δ = thickness``) seeded with ``v_y = A U sin(2π mode x / L_x) Σ exp(-(y - y_layer)²/(2 (2δ)²))``
    (``A = amplitude``), uniform ρ0 and T0.  Needs d >= 2."""
    if grid.ndim < 2:
        raise ValueError(f"initial.type='kelvin_helmholtz': needs a 2D or 3D grid, got shape {grid.shape}")
    rho0, T0, _ = background(eos, p)
    rho, v, T = _uniform(grid, rho0, T0)
    X = grid.mesh(sparse=False)
    y, Ly = X[1], grid.length[1]
    U, delta = p["velocity"], p["thickness"]
    v[0] = U * (np.tanh((y - Ly / 4) / delta) - np.tanh((y - 3 * Ly / 4) / delta) - 1.0)
    envelope = sum(np.exp(-((y - c) ** 2) / (2 * (2 * delta) ** 2)) for c in (Ly / 4, 3 * Ly / 4))
    v[1] = p["amplitude"] * U * np.sin(_phase(grid, p)) * envelope
    return rho, v, T
