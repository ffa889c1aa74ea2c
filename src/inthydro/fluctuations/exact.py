"""The exact update of the linearized fluctuating equations: an Ornstein–Uhlenbeck process per
mode (docs/theory/fluctuations.md#fluctuations).

Linearized about a uniform state at rest, each evolved mode's conserved amplitudes
``ŷ = (δρ̂, δĵ, δê)`` obey ``dŷ = L_c ŷ dt + noise`` with the drift ``L_c = J L J⁻¹`` and the
stationary covariance ``(N/ΔV) C_c``, ``C_c = J C Jᵀ``: ``L`` and ``J`` the model's
:class:`~inthydro.models.linear.Linearization` (the linearized Eqs. 10–12 with 13, 16, 18;
docs/theory/laws.md#linear-modes) about the mean state of the first state stepped
(:func:`~inthydro.models.linear.mean_state`), ``C`` the covariance that
:class:`~inthydro.fluctuations.modes.LinearFluctuations` adds for ``k_B``.  Over a step h the
exact solution is (Gillespie, Phys. Rev. E 54, 2084, 1996, for the scalar case; Risken,
*The Fokker–Planck Equation*, §3.7, for the matrix one)

    ŷ(t + h) = E ŷ(t) + R ξ̂ / √ΔV,   E = exp(L_c h),   R R† = C_c − E C_c E†,

with R the principal square root and ``ξ̂`` the DFT of unit white noise in every cell (``⟨ξ̂ ξ̂†⟩ = N``, with the symmetry of a real
field's spectrum).  The covariance ``C_c − E C_c E†`` of the increment is the exact
``∫_0^h e^{L s} Q e^{L† s} ds`` because C is stationary (``L C + C L† = −Q``).  Static statistics
are therefore exact for any h, and so are the frame-to-frame correlations: the frames of such a
run are samples of the linear theory's process at the frame times, whatever the step.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from ..integrators.base import add_scheme
from ..models.linear import expm, mean_state
from .modes import LinearFluctuations
from .noise import RandomFluxes


#: the largest relative departure from the uniform mean (|δρ/ρ0|, |δT/T0|, |v|/c) at which the
#: exact update runs without a warning that it drops every nonlinear term
FAR_FROM_UNIFORM = 0.1


@add_scheme("ornstein-uhlenbeck", kind="stochastic")
def ornstein_uhlenbeck(equation, dt):
    """The exact per-mode exponential update of the equations linearized about the mean state
    of the first state it steps (module doc; Gillespie, Phys. Rev. E 54, 2084, 1996): static and
    dynamic statistics exact for any Δt; one sample of unit noise per cell and conserved field
    per step, drawn with ``equation.rng`` by the random fluxes' unit normals (``normals.plain``).

    ``equation`` is an :class:`~inthydro.integrators.equation.Equation` with its noise; its drift (the model's
    nonlinear rhs) is *not* used — the model (``equation.fluxes.model``) and ``k_B``
    (``equation.fluxes.boltzmann``) define the linear dynamics.  The mean state must be at rest
    (the linearization has no advection by a mean flow).  The mean of every field is kept
    exactly, so the totals are conserved."""
    fluxes = equation.fluxes
    if not isinstance(fluxes, RandomFluxes):
        raise ValueError(f"integrator='ornstein-uhlenbeck': updates the linearized equations "
                         f"with the noise that balances their dissipation (fluctuations.noise = "
                         f"'interpolant'), not {type(fluxes).__name__}")
    model = fluxes.model
    grid, transforms = model.grid, model.transforms
    cache = {}

    def operators(y):
        rho0, v0, T0 = mean_state(model, y)
        c = float(np.sqrt(model.eos.sound_speed_squared(rho0, T0)))
        if float(np.sqrt(v0 @ v0)) > 1e-10 * c:
            raise ValueError(f"integrator='ornstein-uhlenbeck': the mean velocity "
                             f"{np.array2string(v0, precision=6)} is not 0; the exact update "
                             "linearizes about a fluid at rest")
        rho, v, T = model.primitives(y)
        far = grid.layout.max(max(float(np.max(np.abs(rho / rho0 - 1.0))),
                                  float(np.max(np.abs(T / T0 - 1.0))),
                                  float(np.max(np.sqrt(np.sum(v * v, axis=0)))) / c))
        if far > FAR_FROM_UNIFORM:
            warnings.warn(f"integrator='ornstein-uhlenbeck': the state is far from its uniform "
                          f"mean (largest |δρ/ρ0|, |δT/T0|, |v|/c = {far:.3g}); the exact update "
                          "evolves the linearized equations, without advection or any other "
                          "nonlinear term", UserWarning, stacklevel=2)
        modes = LinearFluctuations(model, fluxes.boltzmann, rho0, T0)
        J = modes.jacobian
        drift = modes.drift_conserved()
        C = J @ modes.covariance @ J.T
        E = expm(drift * dt)
        increment = C - E @ C @ np.conj(np.swapaxes(E, -1, -2))
        increment = 0.5 * (increment + np.conj(np.swapaxes(increment, -1, -2)))
        # the principal square root: unique, so R(−k) = R(k)* like E, and the updated spectrum
        # stays that of a real field (a Cholesky factor would fail on an undamped mode)
        w, V = np.linalg.eigh(increment)
        R = (V * np.sqrt(np.clip(w, 0.0, None))[..., None, :]) @ np.conj(np.swapaxes(V, -1, -2))
        frozen = ~modes.evolved
        E[frozen] = np.eye(modes.size)
        R[frozen] = 0.0
        scale = 1.0 / math.sqrt(grid.cell_volume)
        # (n, n, *spectral_shape) for broadcasting against (n, *spectral_shape) spectra
        return (np.moveaxis(E, (-2, -1), (0, 1)).copy(),
                np.moveaxis(R * scale, (-2, -1), (0, 1)).copy())

    def step(y):
        if "E" not in cache:
            cache["E"], cache["R"] = operators(y)
        E, R = cache["E"], cache["R"]
        yhat = transforms.forward(y)
        noise = transforms.forward(fluxes.normals.plain(equation.rng, y.shape[0]))
        out = np.einsum("ab...,b...->a...", E, yhat) + np.einsum("ab...,b...->a...", R, noise)
        return transforms.inverse(out)

    return step
