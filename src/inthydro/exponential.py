"""Exponential integrators: the linear part about the mean state exact, the rest explicit
(docs/theory.md §15).

Split a model's equations as ``dy/dt = L y + N(y)``: ``L`` the equations linearized about the
mean state ``(ρ0, v0, T0)`` of the run — per wavevector the transverse rate, the longitudinal
3×3 block of the linear modes (2×2 isothermal; docs/theory.md §6, built by
:class:`~inthydro.fluctuations.modes.LinearFluctuations` with the model's own effective
wavevector ``m(k)``: ``k f̂`` for the integral model, ``k`` for the reference) and the advection
``−i m·v0`` by the mean flow, taken to the conserved amplitudes; ``N(y) = rhs(y) − L y`` the
rest, explicit.  The steppers are exponential Runge–Kutta methods given as data
(:data:`TABLEAUS`), each ``(equation, dt) -> step`` for a :class:`SplitEquation` like the
Runge–Kutta steppers of :mod:`inthydro.stepping`; their coefficients are the functions
``φ_k(c Δt L)`` per wavevector (:func:`phi_functions`).
"""
from __future__ import annotations

import math

import numpy as np

from .fluctuations.exact import mean_state
from .fluctuations.modes import LinearFluctuations

#: the norm below which the scaled matrix's Taylor series is summed (16 terms: a remainder
#: below 0.5¹⁶/16! ≈ 7e-19)
_THETA = 0.5
_TERMS = 16


def phi_functions(A, order):
    """``(φ_0(A), …, φ_order(A))`` of each matrix of the stack ``A`` ``(..., n, n)``, with
    ``φ_0(z) = e^z``, ``φ_{k+1}(z) = (φ_k(z) − 1/k!)/z`` (entire functions; ``φ_k(0) = 1/k!``).

    Scaling and modified squaring (Skaflestad & Wright, Appl. Numer. Math. 59, 783, 2009, §2):
    per matrix ``X = A/2^s`` with ``‖X‖_1 ≤ 1/2``, ``φ_order(X)`` by its Taylor series (Horner),
    the lower ones by ``φ_k = 1/k! + X φ_{k+1}``, then ``s`` doublings
    ``φ_k(2X) = 2^{−k} [φ_0(X) φ_k(X) + Σ_{j=1}^{k} φ_j(X)/(k−j)!]`` — no cancellation near
    ``z = 0``, none for confluent or defective eigenvalues, and no overflow for strongly damped
    ones.  Each matrix gets its own ``s``."""
    A = np.asarray(A, dtype=complex)
    n = A.shape[-1]
    eye = np.eye(n, dtype=complex)
    norm = np.abs(A).sum(axis=-2).max(axis=-1)
    with np.errstate(divide="ignore"):
        s = np.ceil(np.log2(norm / _THETA))
    s = np.where(norm > _THETA, s, 0).astype(int)
    X = A * np.ldexp(1.0, -s)[..., None, None]
    top = np.broadcast_to(eye, A.shape).copy()
    for j in range(_TERMS, 0, -1):
        top = eye + (X @ top) / (order + j)
    phis = [None] * (order + 1)
    phis[order] = top / math.factorial(order)
    for k in range(order - 1, -1, -1):
        phis[k] = eye / math.factorial(k) + X @ phis[k + 1]
    for i in range(int(s.max()) if s.size else 0):
        active = (s > i)[..., None, None]
        doubled = [phis[0] @ phis[0]]
        for k in range(1, order + 1):
            total = phis[0] @ phis[k]
            for j in range(1, k + 1):
                total = total + phis[j] / math.factorial(k - j)
            doubled.append(total / 2.0 ** k)
        phis = [np.where(active, new, old) for new, old in zip(doubled, phis)]
    return tuple(phis)


class MeanStateLinearization:
    """The linear operator ``L`` of ``model`` about the uniform state ``(rho0, v0, T0)``, per
    wavevector of the half spectrum, and the matrix functions of it that a step needs.

    In primitive amplitudes ``x = (δρ, δv, δT)`` (``(δρ, δv)`` isothermal), with ``m̂ = m/|m|``,
    ``L_x = B M Bᵀ + λ_⊥ (1 − m̂ m̂ᵀ)_v − i (m·v0) 1``: ``M`` the longitudinal block of
    docs/theory.md §6 for ``(δρ, δv_∥, δT)`` at ``k_eff = |m|``, ``B`` its embedding
    (``δv = m̂ δv_∥``), ``λ_⊥ = −η0 |m|²/ρ0`` the shear rate; linearized about a moving state the
    primitive equations are those at rest plus the advection ``v0·∇`` (Galilean invariance of
    the linear terms, in both models), so the mean flow is exact too.  On the conserved
    amplitudes ``L = J L_x J⁻¹`` with ``J = ∂(ρ, j[, e])/∂(ρ, v[, T])`` at ``(ρ0, v0, T0)``.
    A function ``f(L) = J [B f(M − i m·v0) Bᵀ + f(λ_⊥ − i m·v0) (1 − m̂ m̂ᵀ)_v] J⁻¹`` needs the
    functions of a 3×3 (2×2) matrix and a number per mode only.  The modes the model does not
    evolve (``m = 0``: ``k = 0``, removed Nyquist and dealiased modes) have ``L = 0`` and
    ``f(L) = f(0) 1`` exactly, so the totals move only by what ``N`` moves them: round-off."""

    def __init__(self, model, rho0, v0, T0):
        modes = LinearFluctuations(model, 1.0, rho0, T0)   # k_B: its covariance is not used here
        d, n = model.ndim, modes.size
        self.model, self.size = model, n
        self.rho0, self.T0 = rho0, T0
        self.v0 = v0 = np.asarray(v0, dtype=float)
        m = modes.wavevectors
        self.evolved = modes.evolved
        length = np.sqrt(np.sum(m * m, axis=0))
        along = np.zeros_like(m)
        along[0] = length
        drift = modes.drift(along)                        # L_x with m along the first axis
        self._long_index = [0, 1] + ([d + 1] if modes.energy else [])
        idx = self._long_index
        self.longitudinal = drift[..., idx, :][..., :, idx]
        self.transverse = -modes.eta * length ** 2 / rho0
        self.advection = -1j * np.tensordot(v0, m, axes=1)
        unit = np.where(self.evolved, m / np.where(self.evolved, length, 1.0), 0.0)
        unit[0] = np.where(self.evolved, unit[0], 1.0)
        unit = np.moveaxis(unit, 0, -1)                   # (..., d)
        self._embed = np.zeros(unit.shape[:-1] + (n, len(idx)))
        self._embed[..., 0, 0] = 1.0
        self._embed[..., 1:d + 1, 1] = unit
        if modes.energy:
            self._embed[..., d + 1, 2] = 1.0
        self._perp = np.zeros(unit.shape[:-1] + (n, n))
        self._perp[..., 1:d + 1, 1:d + 1] = np.eye(d) - unit[..., :, None] * unit[..., None, :]
        J = modes.jacobian.copy()
        J[1:d + 1, 0] = v0
        if modes.energy:
            J[d + 1, 0] += 0.5 * float(v0 @ v0)
            J[d + 1, 1:d + 1] = rho0 * v0
        self.jacobian, self._inverse = J, np.linalg.inv(J)
        #: ``L`` on the conserved amplitudes, ``(n, n, *spectral_shape)``
        self.matrix = self._assemble(
            self.longitudinal + self.advection[..., None, None] * np.eye(len(idx)),
            self.transverse + self.advection, zero=0.0)

    @classmethod
    def of_state(cls, model, y):
        """The linearization about the mean state of ``y`` (:func:`~.fluctuations.exact.mean_state`)."""
        return cls(model, *mean_state(model, y))

    def _assemble(self, block, scalar, zero):
        """``J [B block Bᵀ + scalar (1 − m̂ m̂ᵀ)_v] J⁻¹`` as ``(n, n, *spectral_shape)``, and
        ``zero 1`` on the modes not evolved."""
        B = self._embed
        full = B @ block @ np.swapaxes(B, -1, -2) + scalar[..., None, None] * self._perp
        full = self.jacobian @ full @ self._inverse
        full[~self.evolved] = zero * np.eye(self.size)
        return np.moveaxis(full, (-2, -1), (0, 1)).copy()

    def functions(self, scale, order):
        """``(φ_0(scale L), …, φ_order(scale L))``, each ``(n, n, *spectral_shape)``."""
        r = len(self._long_index)
        shift = self.advection[..., None, None] * np.eye(r)
        block = phi_functions(scale * (self.longitudinal + shift), order)
        scalar = phi_functions((scale * (self.transverse + self.advection))[..., None, None], order)
        return [self._assemble(b, s[..., 0, 0], 1.0 / math.factorial(k))
                for k, (b, s) in enumerate(zip(block, scalar))]

    def apply(self, matrix, spectrum):
        """``matrix ŷ`` mode by mode: ``(n, n, *spectral_shape)`` on ``(n, *spectral_shape)``."""
        return np.einsum("ab...,b...->a...", matrix, spectrum)


class SplitEquation:
    """``dy/dt = L y + N(y)`` for ``model``: ``rhs`` the model's, ``L`` its linearization about
    the mean state of the states it is asked about (:class:`MeanStateLinearization`, made on
    first use and again only when the mean state moves by more than round-off — the totals are
    conserved, so in a run it is made once), ``N = rhs − L``.

    :meth:`rates` are what is left to limit the step: the rates of ``N``."""

    def __init__(self, model):
        from .models.integral import IntegralModel
        from .models.navier_stokes import NavierStokesModel
        if not isinstance(model, (IntegralModel, NavierStokesModel)):
            raise ValueError(f"integrator: the exponential integrators linearize the integral "
                             f"model or the reference, not {type(model).__name__} (model.form = "
                             "'sph' has other linear modes, docs/theory.md §14)")
        self.model = model
        self.transforms = model.transforms
        self._linear = None

    def rhs(self, y):
        return self.model.rhs(y)

    def linearization(self, y):
        """The :class:`MeanStateLinearization` about the mean state of ``y``."""
        rho0, v0, T0 = mean_state(self.model, y)
        lin = self._linear
        if lin is not None:
            scale = math.sqrt(lin.model.eos.sound_speed_squared(lin.rho0, lin.T0))
            if (abs(rho0 - lin.rho0) <= 1e-12 * lin.rho0 and abs(T0 - lin.T0) <= 1e-12 * lin.T0
                    and float(np.max(np.abs(v0 - lin.v0), initial=0.0)) <= 1e-12 * scale):
                return lin
        self._linear = lin = MeanStateLinearization(self.model, rho0, v0, T0)
        return lin

    def rates(self, y):
        """Upper bounds of the rates of ``N`` at ``y`` (cf. :meth:`FluidModel.rates`), with
        ``k_max`` the model's :attr:`~inthydro.models.base.FluidModel.max_wavenumber` and the
        mean state's ``v0, c0, ν0, χ0``:

        ``advective``  ``(max|v − v0| + max|c − c0|) k_max``: advection by the flow less the
                       mean, and the sound speed's departure from the mean state's,
        ``viscous``    ``max|ν − ν0| k_max²``, ``ν = (4/3 η + ζ)/ρ``,
        ``thermal``    ``max|χ − χ0| k_max²``, ``χ = κ/(ρ c_v)`` (not there when isothermal).

        Sound and diffusion at the mean state are in ``L``, exact; none of them limits the step."""
        model = self.model
        lin = self.linearization(y)
        rho, v, T = model.primitives(y)
        eos, tr, k = model.eos, model.transport, model.max_wavenumber
        rho0, T0 = lin.rho0, lin.T0
        flow = np.sqrt(np.sum((v - lin.v0.reshape((-1,) + (1,) * model.ndim)) ** 2, axis=0))
        c = eos.sound_speed(rho, T)
        c0 = float(np.sqrt(eos.sound_speed_squared(rho0, T0)))
        nu = lambda r, t: (4.0 / 3.0 * tr.eta(r, t) + tr.zeta(r, t)) / r  # noqa: E731
        rates = {"advective": (float(np.max(flow)) + float(np.max(np.abs(c - c0)))) * k,
                 "viscous": float(np.max(np.abs(nu(rho, T) - nu(rho0, T0)))) * k * k}
        if model.energy:
            chi = lambda r, t: tr.kappa(r, t) / (r * eos.cv)  # noqa: E731
            rates["thermal"] = float(np.max(np.abs(chi(rho, T) - chi(rho0, T0)))) * k * k
        return rates


def exponential_stages(stages):
    """The stepper ``(equation, dt) -> step`` of an exponential Runge–Kutta method given as data
    (Hochbruck & Ostermann, Acta Numerica 19, 209, 2010, §2.3).  From ``U_0 = y``, stage i is

        U_i = φ_0(γ_i Δt L) U_{b_i} + Δt Σ_j a_ij(Δt L) N(U_j),
        a_ij = Σ w φ_k(f Δt L)   over the terms (k, f, w) of stage i's entry j,

    for ``stages[i-1] = (b_i, γ_i, {j: ((k, f, w), …)})`` (``φ_k(0 · Δt L) = 1/k!``); the last
    stage is the step.  ``equation`` is a :class:`SplitEquation`; the operators are made on the
    first state stepped.  Per step: one forward transform of the state, and per evaluation of
    ``N`` one inverse (the stage) and one forward (its rhs)."""
    needed = {}
    for _, gamma, terms in stages:
        needed[gamma] = max(needed.get(gamma, 0), 0)
        for entry in terms.values():
            for k, f, _ in entry:
                needed[f] = max(needed.get(f, 0), k)

    def factory(equation, dt):
        F = equation.transforms
        cache = {}

        def operators(y):
            lin = equation.linearization(y)
            if cache.get("linear") is not lin:
                cache.clear()
                cache["linear"] = lin
                phis = {f: (None if f == 0 else lin.functions(f * dt, order))
                        for f, order in needed.items()}
                coefficient = {}

                def combine(entry):
                    key = tuple(entry)
                    if key not in coefficient:
                        if all(f == 0 for _, f, _ in entry):     # a multiple of the identity
                            coefficient[key] = dt * sum(w / math.factorial(k) for k, _, w in entry)
                        else:
                            coefficient[key] = dt * sum(w * (phis[f][k] if f else
                                                             np.eye(lin.size)[(...,) + (None,) *
                                                                              lin.evolved.ndim]
                                                             / math.factorial(k))
                                                        for k, f, w in entry)
                    return coefficient[key]

                cache["stages"] = [(b, None if gamma == 0 else phis[gamma][0],
                                    [(j, combine(entry)) for j, entry in terms.items()])
                                   for b, gamma, terms in stages]
            return cache["linear"], cache["stages"]

        def step(y):
            lin, plan = operators(y)
            spectra = [F.forward(y)]
            fields = [y]
            tendencies = []
            for b, exponential, terms in plan:
                while len(tendencies) < max(j for j, _ in terms) + 1:
                    j = len(tendencies)
                    tendencies.append(F.forward(equation.rhs(fields[j]))
                                      - lin.apply(lin.matrix, spectra[j]))
                out = spectra[b] if exponential is None else lin.apply(exponential, spectra[b])
                for j, c in terms:
                    out = out + (c * tendencies[j] if np.ndim(c) == 0 else lin.apply(c, tendencies[j]))
                spectra.append(out)
                fields.append(F.inverse(out))
            return fields[-1]

        return step

    return factory


#: the exponential Runge–Kutta methods as data (:func:`exponential_stages`)
TABLEAUS = {
    # Cox & Matthews, J. Comput. Phys. 176, 430 (2002), Eqs. 26–29: a = e^{Lh/2} u + (h/2) φ1(Lh/2)
    # N(u), b likewise from N(a), c = e^{Lh/2} a + (h/2) φ1(Lh/2) (2N(b) − N(u)), and
    # u' = e^{Lh} u + h [(φ1 − 3φ2 + 4φ3) N(u) + 2(φ2 − 2φ3)(N(a) + N(b)) + (4φ3 − φ2) N(c)]
    "etdrk4": ((0, 0.5, {0: ((1, 0.5, 0.5),)}),
               (0, 0.5, {1: ((1, 0.5, 0.5),)}),
               (1, 0.5, {0: ((1, 0.5, -0.5),), 2: ((1, 0.5, 1.0),)}),
               (0, 1.0, {0: ((1, 1.0, 1.0), (2, 1.0, -3.0), (3, 1.0, 4.0)),
                         1: ((2, 1.0, 2.0), (3, 1.0, -4.0)),
                         2: ((2, 1.0, 2.0), (3, 1.0, -4.0)),
                         3: ((2, 1.0, -1.0), (3, 1.0, 4.0))})),
    # Lawson, SIAM J. Numer. Anal. 4, 372 (1967): classical RK4 in the variable e^{−tL} y
    "if-rk4": ((0, 0.5, {0: ((0, 0.5, 0.5),)}),
               (0, 0.5, {1: ((0, 0, 0.5),)}),
               (0, 1.0, {2: ((0, 0.5, 1.0),)}),
               (0, 1.0, {0: ((0, 1.0, 1 / 6),), 1: ((0, 0.5, 1 / 3),), 2: ((0, 0.5, 1 / 3),),
                         3: ((0, 0, 1 / 6),)})),
}


def etdrk4(equation, dt):
    """ETDRK4 of Cox & Matthews (J. Comput. Phys. 176, 430, 2002): fourth order, exact for the
    linear part ``L``, four evaluations of the rhs per step; its φ functions by
    :func:`phi_functions` (for diagonal L, Kassam & Trefethen's contour integrals, SIAM J. Sci.
    Comput. 26, 1214, 2005, solve the same cancellation).  :data:`TABLEAUS` ``["etdrk4"]``."""
    return exponential_stages(TABLEAUS["etdrk4"])(equation, dt)


def integrating_factor_rk4(equation, dt):
    """The integrating-factor RK4 of Lawson (SIAM J. Numer. Anal. 4, 372, 1967): classical RK4
    for ``e^{−tL} y``, fourth order, exact for ``L``, its coefficients ``e^{L h/2}`` and
    ``e^{L h}`` only.  :data:`TABLEAUS` ``["if-rk4"]``."""
    return exponential_stages(TABLEAUS["if-rk4"])(equation, dt)


STEPPERS = {"etdrk4": etdrk4, "if-rk4": integrating_factor_rk4}


def ladder(limit):
    """``limit`` rounded down to a step of the ladder ``2^(i/8)``: an adaptive run's steps take
    a few values only, so that the coefficients of each are made once (at most 9 % below the
    limit)."""
    if not (math.isfinite(limit) and limit > 0):
        return limit
    return 2.0 ** (math.floor(8.0 * math.log2(limit) + 1e-9) / 8.0)
