"""The fluctuating equations linearized about a uniform state, mode by mode (docs/theory.md §13).

About ``(ρ0, v = 0, T0)`` a model's equations with their random fluxes are, for each evolved
wavevector k, the linear stochastic equation ``dx = L(k) x dt + noise`` for the primitive
amplitudes ``x = (δρ, δv_a, δT)`` (``(δρ, δv_a)`` when isothermal), with the drift

    L_ρv = −i ρ0 m,   L_vρ = −i m (∂P/∂ρ)_T / ρ0,   L_vT = −i m (∂P/∂T)_ρ / ρ0,
    L_vv = −[η |m|² 1 + (η/3 + ζ) m mᵀ] / ρ0,
    L_Tv = −i T0 (∂P/∂T)_ρ mᵀ / (ρ0 c_v),   L_TT = −κ |m|² / (ρ0 c_v),

``m = m(k)`` the model's effective wavevector (:attr:`~inthydro.models.base.FluidModel.wavevectors`:
``k f̂(k)`` for the integral model, docs/theory.md §6; ``k`` for the reference), and a noise whose
covariance per unit time is ``Q = −(L C + C L†)`` (the discrete fluctuation–dissipation balance
that :mod:`inthydro.fluctuations.noise` obeys at every k) for the equilibrium covariance

    C = diag(ρ0 k_B T0 / (∂P/∂ρ)_T,  k_B T0/ρ0 (d times),  k_B T0² / (ρ0 c_v)),

in the normalisation of the structure factors, ``C_AB = S_AB = ΔV ⟨δÂ δB̂*⟩ / N`` with ``Â`` the
unnormalised DFT over the N cells (:mod:`inthydro.fluctuations.structure`).  Transport
coefficients are taken at ``(ρ0, T0)``.

Everything here is per mode and closed-form: the exact Ornstein–Uhlenbeck update, the discrete
Lyapunov predictions of a stepper's Δt bias and the dynamic structure factor are built on it.
"""
from __future__ import annotations

import numpy as np

from .._checks import finite_number


class LinearFluctuations:
    """The per-mode drift ``L(k)``, equilibrium covariance ``C`` and noise covariance ``Q(k)`` of
    ``model`` linearized about ``(rho0, 0, T0)`` for Boltzmann's constant ``boltzmann``.

    Attributes
    ----------
    variables : names of the primitive amplitudes, ``("rho", "vx", …, "T")``
    wavevectors : the model's ``m(k)``, ``(d, *spectral_shape)``, zero on the Nyquist modes that
        the model removes (docs/theory.md §5)
    evolved : bool ``(*spectral_shape)``, the modes the model evolves (``m ≠ 0``): the others —
        ``k = 0``, the Nyquist modes of even axes, the modes outside a dealiasing band and any
        zero of ``f̂`` — carry no drift and no noise
    covariance : ``C``, ``(n, n)``
    jacobian : ``∂(ρ, j, e)/∂(ρ, v, T)`` at the uniform state, ``(n, n)``: conserved amplitudes
        are ``jacobian @ x``
    """

    def __init__(self, model, boltzmann, rho0, T0):
        self.model = model
        self.boltzmann = kB = finite_number("boltzmann", boltzmann, above=0)
        self.rho0 = rho0 = finite_number("rho0", rho0, above=0)
        self.T0 = T0 = finite_number("T0", T0, above=0)
        d, eos, tr = model.ndim, model.eos, model.transport
        self.energy = model.energy
        self.variables = ("rho", *(f"v{ax}" for ax in model.grid.axes)) + (("T",) if self.energy else ())
        self.size = n = len(self.variables)
        grid = model.grid
        kept = grid.remove_nyquist_modes(np.ones(grid.spectral_shape)) > 0
        self.wavevectors = np.where(kept, np.asarray(model.wavevectors, dtype=float), 0.0)
        self.evolved = np.sum(self.wavevectors ** 2, axis=0) > 0
        self.dP_drho = float(eos.dP_drho(rho0, T0))
        if not self.dP_drho > 0:
            raise ValueError(f"(dP/drho)_T={self.dP_drho:.6g} at rho0={rho0}, T0={T0}: must be > 0 "
                             "for an equilibrium with finite density fluctuations")
        self.dP_dT = float(eos.dP_dT(rho0, T0)) if self.energy else 0.0
        self.cv = float(eos.cv) if self.energy else None
        self.eta = float(tr.eta(rho0, T0))
        self.zeta = float(tr.zeta(rho0, T0))
        self.kappa = float(tr.kappa(rho0, T0)) if self.energy else 0.0
        diag = [rho0 * kB * T0 / self.dP_drho] + [kB * T0 / rho0] * d
        if self.energy:
            diag.append(kB * T0 * T0 / (rho0 * self.cv))
        self.covariance = np.diag(diag)
        J = np.zeros((n, n))
        J[0, 0] = 1.0
        J[1:d + 1, 1:d + 1] = rho0 * np.eye(d)
        if self.energy:
            u = float(eos.internal_energy(rho0, T0))
            P = float(eos.pressure(rho0, T0))
            # (∂u/∂ρ)_T = u/ρ − (T (∂P/∂T)_ρ − P)/ρ for the energy density u (thermodynamics)
            J[d + 1, 0] = u / rho0 - (T0 * self.dP_dT - P) / rho0
            J[d + 1, d + 1] = rho0 * self.cv
        self.jacobian = J

    def __repr__(self):
        return (f"LinearFluctuations({self.model!r}, boltzmann={self.boltzmann!r}, "
                f"rho0={self.rho0!r}, T0={self.T0!r})")

    def drift(self):
        """``L(k)`` for every wavevector of the half spectrum: ``(*spectral_shape, n, n)``
        complex (zero where the model evolves nothing)."""
        d, n, rho0, T0 = self.model.ndim, self.size, self.rho0, self.T0
        m = np.moveaxis(self.wavevectors, 0, -1)                     # (..., d)
        m2 = np.sum(m * m, axis=-1)
        L = np.zeros(m.shape[:-1] + (n, n), dtype=complex)
        v = slice(1, d + 1)
        L[..., 0, v] = -1j * rho0 * m
        L[..., v, 0] = -1j * m * self.dP_drho / rho0
        eye = np.eye(d)
        L[..., v, v] = -(self.eta * m2[..., None, None] * eye
                         + (self.eta / 3.0 + self.zeta) * m[..., :, None] * m[..., None, :]) / rho0
        if self.energy:
            L[..., v, d + 1] = -1j * m * self.dP_dT / rho0
            L[..., d + 1, v] = -1j * T0 * self.dP_dT * m / (rho0 * self.cv)
            L[..., d + 1, d + 1] = -self.kappa * m2 / (rho0 * self.cv)
        return L

    def noise_covariance(self, drift=None):
        """``Q(k) = −(L C + C L†)``, the covariance per unit time of the random fluxes' primitive
        amplitudes in the structure-factor normalisation: ``(*spectral_shape, n, n)``."""
        L = self.drift() if drift is None else drift
        C = self.covariance
        LC = L @ C
        return -(LC + np.conj(np.swapaxes(LC, -1, -2)))

    def to_conserved(self, matrix):
        """A covariance of primitive amplitudes as one of conserved amplitudes, ``J M Jᵀ``."""
        J = self.jacobian
        return J @ matrix @ J.T

    def drift_conserved(self, drift=None):
        """``J L J⁻¹``: the drift of the conserved amplitudes ``(δρ, δj, δe)``."""
        L = self.drift() if drift is None else drift
        J = self.jacobian
        return J @ L @ np.linalg.inv(J)
