"""The one per-mode linearization of the laws about a uniform state
(docs/theory/laws.md#linear-modes, docs/theory/fluctuations.md#fluctuations).

Linearized about ``(ρ0, v = 0, T0)``, the integral laws (Eqs. 10–12 with the pressure of Eq. 13,
the viscous stress of Eq. 16 and the heat current of Eq. 18) are exactly the linearized
Navier–Stokes–Fourier equations with the wavevector ``k`` replaced by the model's effective one
``m(k)`` in every gradient (``k f̂(k)`` for the continuum quadrature; the viscous and heat terms
apply the interpolant twice, so ``k² → |m|²``; ``m = k`` for the reference, Eqs. 7–9).  Per mode,
for the primitive amplitudes ``x = (δρ, δv_a, δT)`` (``(δρ, δv_a)`` when isothermal),
``dx/dt = L(m) x`` with

    L_ρv = −i ρ0 m,   L_vρ = −i m (∂P/∂ρ)_T / ρ0,   L_vT = −i m (∂P/∂T)_ρ / ρ0,
    L_vv = −[η |m|² 1 + (η/3 + ζ) m mᵀ] / ρ0,
    L_Tv = −i T0 (∂P/∂T)_ρ mᵀ / (ρ0 c_v),   L_TT = −κ |m|² / (ρ0 c_v),

the transport coefficients taken at ``(ρ0, T0)``: :func:`mode_drift`, the only place this
operator is written.  :class:`Linearization` is it for a model — its effective wavevectors, the
modes it evolves, the drift, the Jacobian to the conserved variables and the mean state a run is
linearized about (:func:`mean_state`); it holds nothing that depends on Boltzmann's constant.
On it stand the exponential integrators (:mod:`inthydro.exponential`, the linear part exact),
:class:`~inthydro.fluctuations.modes.LinearFluctuations` (which adds the equilibrium and noise
covariances for a ``k_B``) and the exact Ornstein–Uhlenbeck update
(:mod:`inthydro.fluctuations.exact`).

Along ``m̂`` the drift splits into the longitudinal block of ``(δρ, δv_∥, δT)`` at
``k_eff = |m|`` — :func:`longitudinal_matrix` (ideal gas), :func:`eos_longitudinal_matrix` (any
equation of state: the barotropic ones decouple δT), :func:`isothermal_matrix` (no energy
equation), each the drift of one mode along ``m̂`` — and each transverse velocity, decaying at
:func:`transverse_rate` ``−η0 k_eff² / ρ0``.
"""
from __future__ import annotations

import numpy as np

from .._checks import finite_number


def mode_drift(wavevectors, rho0, T0, dP_drho, dP_dT=0.0, cv=None, viscosity=0.0,
               bulk_viscosity=0.0, conductivity=0.0):
    """``L(m)`` of the module doc for the effective wavevectors ``wavevectors`` ``(d, ...)``:
    ``(..., n, n)`` complex, ``n = d + 2`` (``d + 1`` without an energy equation, ``cv=None``: no δT
    row or column, and ``dP_dT``, ``conductivity`` unused).  The linearized Eqs. 10–12
    (docs/theory/laws.md#linear-modes; docs/theory/fluctuations.md#fluctuations for the viscous
    block in d dimensions): continuity ``−i ρ0 m·δv``; momentum the gradient of the pressure of
    Eq. 13 and the divergence of the stress of Eq. 16, ``−[η |m|² δv + (η/3 + ζ) m (m·δv)]/ρ0``;
    energy, as the first law ``ρ c_v DT/Dt = −T (∂P/∂T)_ρ ∇·v + …``, the work and the heat current
    of Eq. 18."""
    wavevectors = np.asarray(wavevectors, dtype=float)
    d = wavevectors.shape[0]
    energy = cv is not None
    n = d + (2 if energy else 1)
    m = np.moveaxis(wavevectors, 0, -1)                          # (..., d)
    m2 = np.sum(m * m, axis=-1)
    L = np.zeros(m.shape[:-1] + (n, n), dtype=complex)
    v = slice(1, d + 1)
    L[..., 0, v] = -1j * rho0 * m
    L[..., v, 0] = -1j * m * dP_drho / rho0
    eye = np.eye(d)
    L[..., v, v] = -(viscosity * m2[..., None, None] * eye
                     + (viscosity / 3.0 + bulk_viscosity) * m[..., :, None] * m[..., None, :]) / rho0
    if energy:
        L[..., v, d + 1] = -1j * m * dP_dT / rho0
        L[..., d + 1, v] = -1j * T0 * dP_dT * m / (rho0 * cv)
        L[..., d + 1, d + 1] = -conductivity * m2 / (rho0 * cv)
    return L


def longitudinal_matrix(k_eff, rho0, T0, gas_constant, gamma, viscosity=0.0, bulk_viscosity=0.0,
                        conductivity=0.0):
    """``M`` with ``d/dt (δρ, δv, δT) = M (δρ, δv, δT)`` for one Fourier mode of an ideal gas
    (complex): :func:`mode_drift` of one mode along ``m̂`` with ``(∂P/∂ρ)_T = R T0``,
    ``(∂P/∂T)_ρ = R ρ0``, ``c_v = R/(γ − 1)`` (docs/theory/laws.md#linear-modes)."""
    R = gas_constant
    return mode_drift(np.asarray(k_eff, dtype=float)[None], rho0, T0, R * T0, R * rho0,
                      R / (gamma - 1.0), viscosity, bulk_viscosity, conductivity)


def eos_longitudinal_matrix(k_eff, eos, rho0, T0, viscosity=0.0, bulk_viscosity=0.0,
                            conductivity=0.0):
    """``M`` for any equation of state with constant ``c_v``:

    ``ρ0 ∂t δv = −i k [(∂P/∂ρ)_T δρ + (∂P/∂T)_ρ δT] − (4η/3 + ζ) k² δv``,
    ``ρ0 c_v ∂t δT = −i k T0 (∂P/∂T)_ρ ρ0 δv − κ k² δT`` (the first law,
    ``ρ c_v DT/Dt = −T (∂P/∂T)_ρ ∇·v + …``).  For a barotropic law ``(∂P/∂T)_ρ = 0``: δT
    decouples and decays at ``−κ k²/(ρ0 c_v)``, and sound runs at ``c² = dP/dρ``
    (:func:`mode_drift` of one mode along ``m̂``)."""
    return mode_drift(np.asarray(k_eff, dtype=float)[None], rho0, T0,
                      float(eos.dP_drho(rho0, T0)), float(eos.dP_dT(rho0, T0)), eos.cv,
                      viscosity, bulk_viscosity, conductivity)


def isothermal_matrix(k_eff, rho0, c2, viscosity=0.0, bulk_viscosity=0.0):
    """``M`` with ``d/dt (δρ, δv) = M (δρ, δv)`` for an isothermal model (no energy equation),
    ``c2 = (∂P/∂ρ)_T`` at T0: ``[[0, −i k ρ0], [−i k c2/ρ0, −(4η/3 + ζ) k²/ρ0]]``,
    ``λ = −Γ k² ± i k √(c2 − Γ² k²)`` with ``Γ = (4η/3 + ζ)/(2ρ0)`` (:func:`mode_drift` of
    one mode along ``m̂``, ``cv=None``)."""
    return mode_drift(np.asarray(k_eff, dtype=float)[None], rho0, None, c2,
                      viscosity=viscosity, bulk_viscosity=bulk_viscosity)


def transverse_rate(k_eff, rho0, viscosity):
    """``λ = -η0 k_eff² / ρ0`` of a shear mode."""
    return -viscosity * k_eff**2 / rho0


def expm(matrix):
    """The matrix exponential (``scipy.linalg.expm``), imported at its first use: scipy.linalg
    takes 0.25 s to import, which a run that uses no exponential would pay at start-up."""
    from scipy.linalg import expm as scipy_expm

    return scipy_expm(matrix)


def evolve(k_eff, t, amplitudes, **params):
    """``exp(M t) (δρ, δv, δT)`` for the longitudinal mode of an ideal gas."""
    return evolve_with(longitudinal_matrix(k_eff, **params), t, amplitudes)


def evolve_with(matrix, t, amplitudes):
    """``exp(M t) a`` for any of the matrices above."""
    return expm(matrix * t) @ np.asarray(amplitudes, dtype=complex)


def mean_state(model, y):
    """``(ρ0, v0, T0)`` of the box averages of a state ``y``: the state a linearization is about
    (the totals are conserved, so in a run it does not move)."""
    d = model.ndim
    # over every rank's block on a distributed grid (the same numbers as numpy's mean serially)
    mean = model.grid.layout.sum(y.reshape(y.shape[0], -1).sum(axis=1)) / model.grid.size
    rho0, j0 = float(mean[0]), mean[1:d + 1]
    v0 = j0 / rho0
    if model.energy:
        u0 = float(mean[d + 1]) - 0.5 * rho0 * float(v0 @ v0)
        T0 = float(model.eos.temperature(rho0, u0))
    else:
        T0 = model.state.temperature
    return rho0, v0, T0


class Linearization:
    """``model`` linearized about the uniform state ``(rho0, 0, T0)``, mode by mode (module doc):
    the drift ``L(m)`` of the primitive amplitudes for the model's own effective wavevectors and
    the Jacobian to the conserved ones.  Nothing here depends on Boltzmann's constant
    (:class:`~inthydro.fluctuations.modes.LinearFluctuations` adds the covariances).

    Attributes
    ----------
    variables : names of the primitive amplitudes, ``("rho", "vx", …, "T")``
    size : their number ``n``
    energy : whether the model has an energy equation (a δT amplitude)
    wavevectors : the model's ``m(k)``, ``(d, *spectral_shape)``, zero on the Nyquist modes that
        the model removes (docs/theory/laws.md#nyquist)
    evolved : bool ``(*spectral_shape)``, the modes the model evolves (``m ≠ 0``): the others —
        ``k = 0``, the Nyquist modes of even axes, the modes outside a dealiasing band and any
        zero of ``f̂`` — carry no drift (and no noise)
    dP_drho, dP_dT, cv : ``(∂P/∂ρ)_T``, ``(∂P/∂T)_ρ`` (0 when isothermal) and ``c_v`` (None when
        isothermal) at ``(rho0, T0)``
    eta, zeta, kappa : the transport coefficients at ``(rho0, T0)`` (κ = 0 when isothermal)
    jacobian : ``∂(ρ, j, e)/∂(ρ, v, T)`` at the uniform state at rest, ``(n, n)``: conserved
        amplitudes are ``jacobian @ x`` (:meth:`jacobian_at` about a moving state)
    """

    def __init__(self, model, rho0, T0):
        self.model = model
        self.rho0 = rho0 = finite_number("rho0", rho0, above=0)
        self.T0 = T0 = finite_number("T0", T0, above=0)
        d, eos, tr = model.ndim, model.eos, model.transport
        self.energy = model.energy
        self.variables = ("rho", *(f"v{ax}" for ax in model.grid.axes)) + (("T",) if self.energy else ())
        self.size = n = len(self.variables)
        grid = model.grid
        kept = grid.remove_nyquist_modes(np.ones(grid.local_spectral_shape)) > 0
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
        return f"Linearization({self.model!r}, rho0={self.rho0!r}, T0={self.T0!r})"

    def _drift(self, wavevectors):
        return mode_drift(wavevectors, self.rho0, self.T0, self.dP_drho, self.dP_dT, self.cv,
                          self.eta, self.zeta, self.kappa)

    def drift(self, wavevectors=None):
        """``L(k)`` for every wavevector of the half spectrum: ``(*spectral_shape, n, n)``
        complex (zero where the model evolves nothing); or, given effective ``wavevectors``
        ``(d, ...)`` of one's choosing, ``L`` at those: ``(..., n, n)`` (:func:`mode_drift`)."""
        d = self.model.ndim
        if wavevectors is None:
            wavevectors = self.wavevectors
        wavevectors = np.asarray(wavevectors, dtype=float)
        if wavevectors.shape[:1] != (d,):
            raise ValueError(f"wavevectors shape {wavevectors.shape}: the first axis must have "
                             f"the model's {d} components")
        return self._drift(wavevectors)

    def longitudinal(self, k_eff):
        """The drift of ``(δρ, δv_∥, δT)`` (``(δρ, δv_∥)`` isothermal) along ``m̂`` at
        ``k_eff = |m|`` ``(...)``: ``(..., r, r)``, ``r = 3`` (2 isothermal) —
        docs/theory/laws.md#linear-modes's ``M`` for this model's fluid."""
        return self._drift(np.asarray(k_eff, dtype=float)[None])

    def transverse(self, k_eff):
        """The rate ``−η0 k_eff²/ρ0`` of each velocity amplitude perpendicular to ``m̂``
        (:func:`transverse_rate`)."""
        return transverse_rate(k_eff, self.rho0, self.eta)

    def jacobian_at(self, v0):
        """``∂(ρ, j[, e])/∂(ρ, v[, T])`` at ``(rho0, v0, T0)``: :attr:`jacobian` with the mean
        flow's ``∂j/∂ρ = v0``, ``∂e/∂ρ += |v0|²/2`` and ``∂e/∂v = ρ0 v0``."""
        d, v0 = self.model.ndim, np.asarray(v0, dtype=float)
        J = self.jacobian.copy()
        J[1:d + 1, 0] = v0
        if self.energy:
            J[d + 1, 0] += 0.5 * float(v0 @ v0)
            J[d + 1, 1:d + 1] = self.rho0 * v0
        return J

    def to_conserved(self, matrix):
        """A covariance of primitive amplitudes as one of conserved amplitudes, ``J M Jᵀ``."""
        J = self.jacobian
        return J @ matrix @ J.T

    def drift_conserved(self, drift=None):
        """``J L J⁻¹``: the drift of the conserved amplitudes ``(δρ, δj, δe)``."""
        L = self.drift() if drift is None else drift
        J = self.jacobian
        return J @ L @ np.linalg.inv(J)
