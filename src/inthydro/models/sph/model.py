"""The continuum limits of SPH schemes at fixed smoothing length
(docs/theory/particles.md#sph-limits).

A particle scheme with kernel ``W_SPH = f`` (our f, Eq. 3; ``∇_i W_ij = ∇f(r_i − r_j)``) has, as
the particle spacing → 0 at fixed r0, a limit in which the particle fields are advected exactly
(SPH's ``d/dt`` is Lagrangian: ``∂t + v·∇`` with the spectral ∇), the particle mass density
``σ = m n`` obeys exact continuity, and every ``Σ_j m_j F_ij`` is ``∫ σ(r') F(r, r') dr'`` — a
convolution with the kernel, done with the interpolant's multiplier ``i k f̂`` or the
:class:`~inthydro.convolutions.Convolutions` beside it.

State ``y = (σ, j, ρ)`` of shape ``(d+2, *grid.shape)`` with continuity density — the particle
mass density σ, the particle momentum density ``j = σ v``, the SPH density ρ (``ρ_SPH``) — or
``(σ, j)`` (``d+1``) with summation density, where ``ρ = f * σ`` is no state of its own.  The
model is barotropic and isothermal: ``p = P(ρ_SPH, T0)``.  Right-hand sides:

* ``∂t σ = −∇·j``;
* ``∂t j_b = −(v_b ∇·j + j_a ∂_a v_b) + σ a_b`` (``σ̇ v + σ v̇`` with ``v̇ = −v·∇v + a``),
  ``a`` the scheme's acceleration;
* continuity density: ``∂t ρ = −v·∇ρ + v·I[σ] − I·j`` (``Σ_j m_j v_ij·∇_i W_ij``);
* pressure ``symmetric`` (``p_i/ρ_i² + p_j/ρ_j²``): ``a = −(p/ρ²) I[σ] − I[σ p/ρ²]``;
  ``sum-over-product`` (``(p_i + p_j)/(ρ_i ρ_j)``): ``a = −(p/ρ) I[σ/ρ] − (1/ρ) I[σ p/ρ]``;
* viscosity ``morris``: ``a += (μ/ρ) (Δ_F[Z v] − v Δ_F[Z])``, ``Z = σ/ρ``,
  ``Δ_F[X] = 2 ∫ F(r − r') [X(r) − X(r')] dr'`` with ``F = f'/r``, the multiplier ``−Λ(k)``
  (:mod:`inthydro.convolutions`); ``monaghan``: Monaghan's artificial viscosity, its pair sum
  over the grid's offsets inside the kernel (:class:`~.pairs.MonaghanPairs`), the switch kept;
  ``laminar``: PySPH's ``LaminarViscosity``,
  ``σ a = Σ_s ΔV σσ' 4ν r f'(r)/(r² + η h²) (v − v')/(ρ + ρ')`` (:class:`~.pairs.PairSums`);
* ``gtvf`` density (PySPH's ``GTVFScheme``, :mod:`.gtvf`): ρ carried along the transport
  velocity by ``ContinuityEquationGTVF`` and corrected once a step (:meth:`SPHModel.remap`);
* XSPH (``xsph = ε``): the particles move with ``v̂ = v + (σ v̂ − j)/σ``,
  ``σ(v̂ − v) = −2ε Σ_s ΔV σσ' f(r) (v − v')/(ρ + ρ')``; σ, j and ρ are advected by v̂:
  ``∂t σ = −∇·(σv̂)``, ``∂t j_b = −(v_b ∇·(σv̂) + σv̂_a ∂_a v_b) + σ a_b``,
  ``∂t ρ = −v̂·∇ρ + v·I[σ] − I·j``.

Mass ``∫σ`` and momentum ``∫j`` are conserved to round-off by every form (each term is a pair of an
antisymmetric or a symmetric operator, docs/theory/particles.md#sph-limits); ρ_SPH's total is not a
conserved quantity.
"""
from __future__ import annotations

import math

import numpy as np

from ...convolutions import Convolutions
from ..base import FluidModel
from ..layout import dot
from ..state import StateLayout
from .gtvf import GeneralizedTransportVelocity
from .transport import TransportVelocity
from .pairs import (MONAGHAN_EPSILON, MonaghanPairs, PairSums, PairTerm, density_pair,
                    laminar_weight)

PRESSURE = ("symmetric", "sum-over-product", "adami")
VISCOSITY = ("none", "morris", "monaghan", "laminar", "adami")
DENSITY = ("continuity", "summation", "gtvf")


def _choice(name, value, allowed):
    if value not in allowed:
        raise ValueError(f"{name}={value!r}: must be one of {', '.join(allowed)}")
    return value


def _check_forms(pressure, viscosity, density, xsph, background_pressure, shift_time, edac,
                 incompressible, density_correction=0.0):
    """The forms that go together, or a ``ValueError`` naming the option: the transport-velocity
    forms (``adami`` pressure and viscosity, the shift, EDAC) with summation density and without
    XSPH; GTVF's (``gtvf`` density, its shift and correction) with the symmetric pressure, the
    laminar viscosity or none, no XSPH; the incompressible projection with summation density,
    another pressure, no XSPH."""
    if density == "gtvf":
        if pressure != "symmetric" or viscosity not in ("laminar", "none") or xsph \
                or edac is not None or incompressible:
            raise ValueError(f"density='gtvf': GTVF's forms need pressure='symmetric', viscosity "
                             f"'laminar' or 'none', no xsph, edac or incompressible, not "
                             f"pressure={pressure!r}, viscosity={viscosity!r}, xsph={xsph!r}")
        return
    if density_correction:
        raise ValueError(f"density_correction={density_correction!r}: GTVF's density correction "
                         "needs density='gtvf'")
    adami = pressure == "adami"
    if adami != (viscosity == "adami") and viscosity != "none":
        raise ValueError(f"viscosity={viscosity!r}: the transport-velocity forms go together "
                         "(pressure='adami' takes viscosity 'adami' or 'none', and the other "
                         f"pressures not 'adami'), not with pressure={pressure!r}")
    if adami and (density != "summation" or xsph):
        raise ValueError(f"pressure='adami': needs density='summation' and no xsph (its volumes "
                         f"are the number density's), not density={density!r}, xsph={xsph!r}")
    if not adami and (background_pressure or shift_time or edac is not None):
        raise ValueError(f"shift_time={shift_time!r}, background_pressure={background_pressure!r}, "
                         f"edac={edac is not None}: the transport velocity and EDAC need "
                         "pressure='adami' (or GTVF's, density='gtvf')")
    if incompressible and (adami or density != "summation" or xsph):
        raise ValueError(f"incompressible=True: needs pressure other than 'adami', "
                         f"density='summation' and no xsph, not pressure={pressure!r}, "
                         f"density={density!r}, xsph={xsph!r}")


class SPHStateLayout(StateLayout):
    """``(σ, j[, ρ_SPH][, p])`` of an isothermal SPH limit at ``temperature``: ``continuity``
    keeps the SPH density as a field of the state (index ``d + 1``), ``pressure`` (EDAC) the
    pressure (last; then the particles start at ``rest_density``)."""

    def __init__(self, ndim, temperature, continuity=True, pressure=False, rest_density=1.0):
        super().__init__(ndim, temperature)
        self.continuity = bool(continuity)
        self.pressure = bool(pressure)
        self.rest_density = rest_density
        self.size = ndim + 1 + self.continuity + self.pressure

    def __repr__(self):
        return (f"SPHStateLayout({self.ndim}, {self.temperature}, continuity={self.continuity}"
                + (", pressure=True)" if self.pressure else ")"))

    def names(self, axes):
        return (["sigma"] + [f"j{ax}" for ax in axes] + (["rho"] if self.continuity else [])
                + (["p"] if self.pressure else []))

    def velocity_and_temperature(self, eos, y, v=None, T=None):
        d = self.ndim
        v = np.divide(y[1:d + 1], y[0], out=v)
        if T is None:
            return v, np.full(y[0].shape, self.temperature)
        T[...] = self.temperature
        return v, T

    def conserved(self, eos, rho, v, T):
        """Particles on a lattice with ``m = ρ Δp^d`` and ``ρ_i = ρ``: ``σ = ρ_SPH = ρ``; with a
        pressure of its own (EDAC) the particles start at the rest density and ρ gives only the
        pressure, ``p = P(ρ)``."""
        if self.pressure:
            sigma = np.full(rho.shape, float(self.rest_density))
            return np.concatenate([sigma[None], sigma * v, eos.pressure(rho, T)[None]])
        parts = [rho[None], rho * v] + ([rho[None]] if self.continuity else [])
        return np.concatenate(parts)


class SPHModel(FluidModel):
    """The continuum limit of an SPH scheme (docs/theory/particles.md#sph-limits) on the
    interpolant's grid.

    Parameters
    ----------
    interpolant : :class:`~inthydro.Interpolant` (continuum quadrature)
    eos : a barotropic equation of state (LinearEOS, Tait) or any, held at ``temperature``
    transport : :class:`~inthydro.fluid.Transport`; its constant η is Morris's μ
    temperature : T0 (the model is isothermal)
    pressure, viscosity, density : the forms (:data:`PRESSURE`, :data:`VISCOSITY`,
        :data:`DENSITY`)
    alpha : Monaghan's α; h : the code's smoothing length (Monaghan's ``μ_ij``, the laminar
        viscosity's ``η h²``)
    xsph : XSPH's ε (``XSPHCorrection(eps)``): the particles move with
        ``v̂ = v − ε Σ_j m_j v_ij W_ij/ρ̄_ij``, 0 for ``dr/dt = v``
    rest_density : ρ0 of the laminar and Adami viscosities' ``ν = η/ρ0`` (and EDAC's start)
    edac : None, or ``{"viscosity": ν_e, "sound_speed": c, "average": bool}``: the pressure
        a field of the state, evolved by EDAC's equation (:mod:`.transport`)
    incompressible : the exact projection with the smoothed operators (the incompressible SPH
        schemes' limit, docs/theory/particles.md#pysph-schemes): the rate of j projected on
        ``∇·j = 0``, the equation of state's pressure not used
    background_pressure, shift_time : p_b and τ of the transport velocity ``ṽ = v + τ â``
        (pressure ``adami``, :mod:`.transport`; density ``gtvf``: p_b caps ``min(10|p|, p_b)``,
        :mod:`.gtvf`)
    density_correction : density ``gtvf``: the interval of ``CorrectDensity``, a remap of ρ
        (:meth:`remap`, at every multiple of it: PySPH's dt); 0 for none
    """

    #: its linear modes are the SPH forms' own (docs/theory/particles.md#sph-limits), not the
    #: linearized Eqs. 10–12 of :mod:`inthydro.models.linear`
    linear_modes = False

    def __init__(self, interpolant, eos, transport, temperature, pressure="symmetric",
                 viscosity="none", density="continuity", alpha=1.0, h=None, xsph=0.0,
                 rest_density=1.0, background_pressure=0.0, shift_time=0.0, edac=None,
                 incompressible=False, density_correction=0.0):
        self.pressure_form = _choice("pressure", pressure, PRESSURE)
        self.viscosity_form = _choice("viscosity", viscosity, VISCOSITY)
        self.density_form = _choice("density", density, DENSITY)
        self.interp = interpolant
        self.grid = interpolant.grid
        self.transforms = interpolant.transforms
        self.dealias = interpolant.dealias
        self.conv = Convolutions(interpolant)
        _check_forms(pressure, viscosity, density, xsph, background_pressure, shift_time, edac,
                     incompressible, density_correction)
        self._state = SPHStateLayout(self.grid.ndim, temperature, density != "summation",
                                     edac is not None, rest_density)
        self.eos, self.transport = self._state.fluid(eos, transport)
        if viscosity in ("morris", "laminar", "adami") and not self.transport.eta_law.constant:
            raise ValueError(f"viscosity={viscosity!r}: needs a constant fluid.viscosity (μ_i + "
                             "μ_j of a state-dependent μ is not implemented)")
        self.mu = self.transport.viscosity if viscosity == "morris" else 0.0
        h = interpolant.kernel.r0 if h is None else float(h)
        self.monaghan = None
        if viscosity == "monaghan":
            if not (alpha > 0 and math.isfinite(alpha)):
                raise ValueError(f"viscosity_alpha={alpha!r}: must be > 0")
            self.monaghan = MonaghanPairs(self.grid, interpolant.kernel, float(alpha), h)
        self.xsph = float(xsph)
        self.nu = self.transport.viscosity / rest_density if viscosity == "laminar" else 0.0
        self.pairs = self._density_pairs(interpolant.kernel, h)
        self.incompressible = bool(incompressible)
        self.transport_velocity = None
        if pressure == "adami":
            nu = self.transport.viscosity / rest_density if viscosity == "adami" else 0.0
            self.transport_velocity = TransportVelocity(self, interpolant.kernel, nu, h,
                                                        background_pressure, shift_time, edac)
        elif density == "gtvf":
            self.transport_velocity = GeneralizedTransportVelocity(
                self, interpolant.kernel, background_pressure, shift_time)
        #: GTVF's ``CorrectDensity`` is applied at every multiple of this time (None: no remap)
        self.remap_interval = float(density_correction) or None
        self.wavevectors = interpolant.multiplier.imag
        self.max_wavenumber = self.conv.max_wavenumber

    def remap(self, y):
        """The state after the scheme's once-a-step operation (GTVF's ``CorrectDensity``), at
        every multiple of :attr:`remap_interval`."""
        return y if self.remap_interval is None else self.transport_velocity.correct(y)

    def _density_pairs(self, kernel, h):
        """The pair sums of PySPH's laminar viscosity and of XSPH (:class:`~.pairs.PairSums` on
        ``σσ'/(ρ + ρ')``), or None: ``K = 4ν r f'(r)/(r² + η h²)`` and ``K = −2ε f(r)`` with the
        code's value kernel."""
        d = self.grid.ndim
        terms = []
        if self.nu:
            terms.append(PairTerm("viscous", "density", laminar_weight(kernel, d, h, self.nu),
                                  "v"))
        if self.xsph:
            terms.append(PairTerm("xsph", "density",
                                  lambda r: -2.0 * self.xsph * kernel.value(r, d), "v"))
        if not terms:
            return None
        return PairSums(self.grid, kernel, terms, " and ".join(
            (["viscosity='laminar'"] if self.nu else []) + (["xsph"] if self.xsph else [])))

    def pair_sums(self, sigma, rho, v):
        """The lattice pair sums at σ, ρ_SPH, v: ``{"viscous": σ a, "xsph": σ(v̂ − v)}`` (those the
        scheme has), or None."""
        if self.pairs is None:
            return None
        return self.pairs.sums({"sigma": sigma, "rho": rho}, {"density": density_pair}, {"v": v})

    @staticmethod
    def batch_fields(d, forms):
        """Grid fields one evaluation holds in its transforms (for the memory estimate), for
        ``forms`` an ``[sph]`` section: forward σ, j, v, the pressure fields, [ρ], [Z, Z v];
        inverse ∇·j, ∂v, I[σ], I of each pressure field, [I·j, ∇ρ], [Δ_F Z, Δ_F(Z v)]; the
        tendency; Monaghan's pair fields; [σ v̂] with XSPH; the laminar viscosity's and XSPH's
        padded fields and sums."""
        n_p = 1 if forms["pressure"] == "symmetric" else 2
        cont = forms["density"] == "continuity"
        mu = forms["viscosity"] == "morris"
        xsph = bool(forms.get("xsph", 0.0))
        forward = 1 + 2 * d + n_p + cont + mu * (1 + d) + d * xsph
        inverse = 1 + d * d + d + d * n_p + cont * (1 + d) + mu * (1 + d)
        n_pairs = (forms["viscosity"] == "laminar") + xsph
        pairs = (2 + d + 2 * d * n_pairs) if n_pairs else 0
        if forms["density"] == "gtvf":       # σ̂, the shift; forward, inverse; pairs; tendency
            return (1 + 2 * d) + (3 * d + 3 + d * d) + (1 + d * d + 3 * d + 1 + 2 * d) \
                + pairs + (d + 2)
        if forms["pressure"] == "adami":     # pair fields and sums, the shift, the stress
            return 2 * (2 * d + 1) + d * d + (3 + d) + 4 * d + 2 + 2 * d + 4 * d * d + (d + 1)
        return (forward + inverse + (d + 1 + cont) + 6 * (forms["viscosity"] == "monaghan")
                + pairs)

    def __repr__(self):
        return (f"SPHModel({self.interp!r}, {self.eos!r}, pressure={self.pressure_form!r}, "
                f"viscosity={self.viscosity_form!r}, density={self.density_form!r})")

    # ---- fields -----------------------------------------------------------------------------
    def density(self, y):
        """ρ_SPH of state ``y``: the state's field (continuity) or ``f * σ`` (summation)."""
        if self._state.continuity:
            return y[self.ndim + 1]
        return self.interp.inverse(self.conv.smoothing * self.interp.forward(y[0]))

    def primitives(self, y):
        """``(ρ_SPH, v, T0)``: the SPH density is what the scheme's pressure sees."""
        v, T = self._state.velocity_and_temperature(self.eos, y)
        return self.density(y), v, T

    def field_names(self):
        return super().field_names() + ["sigma"]

    def fields(self, y):
        """``rho`` (ρ_SPH), ``vx…``, ``T``, ``p = P(ρ_SPH)`` (EDAC: the state's p; incompressible:
        ``P(ρ0)`` plus the projection's pressure) and ``sigma``."""
        out = super().fields(y)
        out["sigma"] = y[0]
        if self._state.pressure:
            out["p"] = y[-1]
        if self.incompressible:
            out["p"] = self.incompressible_pressure(y)
        return out

    def gradient(self, a):
        return self.interp.grad(a)

    def _bad_point(self, y):
        """:meth:`~inthydro.models.base.FluidModel.bad_state` on this process's block: None for
        finite values with ``σ > 0`` and ``ρ_SPH > 0`` admitted by the equation of state, else
        ``(key, what, local index)`` of the first offending point (the key orders the checks)."""
        names = self._state.names(self.grid.axes)
        finite = np.isfinite(y)
        if not self.grid.layout.all(finite.all()):
            if finite.all():
                return None
            comp, *index = np.argwhere(~finite)[0]
            return (0, int(comp)), f"{names[comp]} = {y[(comp, *index)]}", tuple(index)
        rho = self.density(y)                 # a transform with summation: on every rank
        for key, (name, field) in enumerate((("sigma", y[0]), ("rho", rho)), 1):
            if (field <= 0).any():
                index = tuple(np.argwhere(field <= 0)[0])
                return (key, 0), f"{name} = {field[index]:.6g}", index
        found = self.eos.violation(rho, self._state.temperature)
        return None if found is None else ((3, 0), *found)

    def rates(self, y):
        """As :meth:`FluidModel.rates` with the exact ``|k|`` of the advection, ``c max|k f̂|``
        for sound, ``max(μ/ρ) max Λ`` for Morris's viscosity and the pair sums' bounds for
        Monaghan's and the laminar one (``σ_j/(ρ_i + ρ_j)`` taken as ``max(σ/ρ)/2``); XSPH moves
        the particles at most ``2ε max(σ/ρ) max|v|`` faster than v."""
        rho, v, T = self.primitives(y)
        c = self.eos.sound_speed(rho, T)
        local = [float(np.max(np.sqrt(np.sum(v * v, axis=0)))), float(np.max(c)),
                 float(np.max(self.mu / rho)), float(np.max(c * y[0] / rho)),
                 float(np.max(y[0] / rho))]
        speed, c_max, nu_max, pair_max, ratio = (float(x) for x in
                                                 self.grid.layout.max(np.array(local)))
        kf = self.interp.max_wavenumber
        if self.xsph:
            speed *= 1.0 + 2.0 * abs(self.xsph) * ratio
        tv = self.transport_velocity
        if tv is not None:
            speed += tv.speed(y)
        rates = {"acoustic": speed * self.max_wavenumber + c_max * kf,
                 "viscous": nu_max * self.conv.max_laplacian}
        if self.monaghan is not None:
            m = self.monaghan
            rates["viscous"] += m.alpha * m.h * pair_max * m.rate_factor
        if self.nu:
            rates["viscous"] += 0.5 * ratio * self.pairs.rate("viscous")
        if tv is not None and tv.nu:
            rates["viscous"] += 0.5 * ratio * tv.pairs.rate("viscous")
        return rates

    # ---- right-hand side --------------------------------------------------------------------
    def rhs(self, y, random=None):
        """``d/dt y`` of the module doc, projected on the model's modes."""
        if random is not None:
            raise ValueError("random: the SPH forms have no random fluxes")
        if self.transport_velocity is not None:
            return self.transport_velocity.rhs(y)
        if self.incompressible:
            return self._incompressible_rhs(y)[0]
        d, I, C = self.ndim, self.interp, self.conv
        sigma, j = y[0], y[1:d + 1]
        v = j / sigma
        rho = self.density(y)
        T0 = self._state.temperature
        pairs = self.pair_sums(sigma, rho, v)
        # the particles' flux σ v̂ (XSPH: σ v̂ = j + σ(v̂ − v)), what advects σ, j and ρ
        flux = j + pairs["xsph"] if self.xsph else j
        p = self.eos.pressure(rho, T0)
        if self.pressure_form == "symmetric":
            X = [sigma * p / rho**2]
        else:
            X = [sigma / rho, sigma * p / rho]
        Z = sigma / rho
        fields = [sigma[None], j, v, *[x[None] for x in X]]
        if self._state.continuity:
            fields.append(rho[None])
        if self.mu:
            fields += [Z[None], Z * v]
        if self.xsph:
            fields.append(flux)
        hat = I.forward(np.concatenate(fields))
        s_hat, j_hat, v_hat = hat[0], hat[1:d + 1], hat[d + 1:2 * d + 1]
        flux_hat = hat[-d:] if self.xsph else j_hat
        n = 2 * d + 1
        x_hat = hat[n:n + len(X)]
        n += len(X)
        G, M = C.gradient, I.multiplier
        back = [dot(G, flux_hat)[None],                            # ∇·(σ v̂)
                (G[:, None] * v_hat[None]).reshape((d * d,) + s_hat.shape),   # ∂_a v_b
                M * s_hat]                                          # I[σ]
        back += [M * xh for xh in x_hat]                            # I[X]
        if self._state.continuity:
            back += [dot(M, j_hat)[None], G * hat[n]]               # I·j, ∇ρ
            n += 1
        if self.mu:
            back += [(C.laplacian * hat[n])[None], C.laplacian * hat[n + 1:n + 1 + d]]
        got = I.inverse(np.concatenate(back))
        div_j, Dv = got[0], got[1:1 + d * d].reshape((d, d) + sigma.shape)
        m = 1 + d * d
        I_sigma = got[m:m + d]
        m += d
        IX = [got[m + i * d:m + (i + 1) * d] for i in range(len(X))]
        m += d * len(X)
        if self.pressure_form == "symmetric":
            acc = -(p / rho**2) * I_sigma - IX[0]
        else:
            acc = -(p / rho) * IX[0] - IX[1] / rho
        out = np.empty_like(y)
        if self._state.continuity:
            div_I_j, grad_rho = got[m], got[m + 1:m + 1 + d]
            carried = flux / sigma if self.xsph else v              # v̂
            out[d + 1] = -dot(carried, grad_rho) + dot(v, I_sigma) - div_I_j
            m += 1 + d
        if self.mu:
            lap_Z, lap_Zv = got[m], got[m + 1:m + 1 + d]
            acc += (self.mu / rho) * (lap_Zv - v * lap_Z)
        out[0] = -div_j
        force = sigma * acc
        if self.monaghan is not None:
            force += self.monaghan.force(sigma, v, rho, self.eos.sound_speed(rho, T0))
        if self.nu:
            force += pairs["viscous"]
        for b in range(d):
            out[1 + b] = -(v[b] * div_j + dot(flux, Dv[:, b])) + force[b]
        return self.project(out)


    def _incompressible_rhs(self, y):
        """``∂t j = P[−(v_b ∇·j + j_a ∂_a v_b) + σ a_viscous]``, P the Leray projection on the
        exact wavevectors (``1 − k kᵀ/|k|²``): the limit of a projection with the smoothed
        gradient ``i k f̂`` and divergence ``i k f̂·``, which is the same projection wherever
        ``f̂ ≠ 0``; ``∂t σ = −∇·j = 0``."""
        d, I, C = self.ndim, self.interp, self.conv
        sigma, j = y[0], y[1:d + 1]
        v = j / sigma
        rho = self.density(y)
        hat = I.forward(np.concatenate([j, v]))
        G = C.gradient
        back = [dot(G, hat[:d])[None], (G[:, None] * hat[None, d:]).reshape((d * d,)
                                                                             + hat.shape[1:])]
        got = I.inverse(np.concatenate(back))
        div_j, Dv = got[0], got[1:].reshape((d, d) + sigma.shape)
        force = np.zeros_like(j)
        pairs = self.pair_sums(sigma, rho, v)
        if pairs is not None:
            force += pairs["viscous"]
        if self.mu:
            Z = sigma / rho
            lap = I.inverse(C.laplacian * I.forward(np.concatenate([Z[None], Z * v])))
            force += sigma * (self.mu / rho) * (lap[1:] - v * lap[0])
        rate = np.stack([-(v[b] * div_j + dot(j, Dv[:, b])) + force[b] for b in range(d)])
        r_hat = I.forward(rate)
        k2 = -np.sum(G * G, axis=0).real
        phi = dot(G, r_hat) / np.where(k2 > 0, -k2, 1.0)       # R = ∇φ + solenoidal
        out = np.zeros_like(y)
        out[1:d + 1] = I.inverse(r_hat - G * phi[None])          # R − ∇φ = R − k (k·R)/|k|²
        return self.project(out), phi

    def incompressible_pressure(self, y):
        """The pressure of the incompressible limit: ``p = P(ρ0) + φ``, φ (mean 0) the potential of
        the rate's gradient part that the projection removes (``∂t j = R − ∇p``)."""
        phi = self._incompressible_rhs(y)[1]
        return (self.eos.pressure(self.density(y), self._state.temperature)
                + self.interp.inverse(phi[None])[0])


def mode_matrix(k, k_eff, smoothing, laplacian, rho0, c2, p0, viscosity=0.0,
                density="continuity"):
    """``M`` with ``d/dt (δσ, δρ, δv) = M (δσ, δρ, δv)`` (continuity density) or ``d/dt (δσ, δv)``
    (summation density, ``δρ = f̂ δσ``) for one Fourier mode about the uniform state ``σ = ρ = ρ0``,
    ``v = 0`` (docs/theory/particles.md#sph-limits): ``k`` the exact wavevector of σ's continuity (d
    components, 0 at a Nyquist entry), ``k_eff = k f̂`` the interpolant's, ``smoothing = f̂``,
    ``laplacian = −Λ``, ``c2 = dP/dρ`` and ``p0 = P`` at ρ0, ``viscosity`` Morris's μ (0 without):

    ``∂t δσ = −i ρ0 k·δv``,  ``∂t δρ = −i ρ0 k_eff·δv``,
    ``ρ0 ∂t δv = −i k_eff [A δσ + B δρ] − μ Λ δv``,  ``A = 2 p0/ρ0``, ``B = c² − 2 p0/ρ0``,

    the same for every pressure form of Eq. 50.  A plane wave (``k ∥ k_eff``) has sound at
    ``λ = −Γ ± i √(k² f̂ (A + B f̂) − Γ²)``, ``Γ = μΛ/(2ρ0)``, with both densities: ``c k f̂``
    for ``p0 = 0`` without viscosity."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    m = np.atleast_1d(np.asarray(k_eff, dtype=float))
    d = k.size
    A, B = 2.0 * p0 / rho0, c2 - 2.0 * p0 / rho0
    nu = viscosity * laplacian / rho0
    n = 2 if density == "continuity" else 1
    M = np.zeros((n + d, n + d), dtype=complex)
    M[0, n:] = -1j * rho0 * k
    if density == "continuity":
        M[1, n:] = -1j * rho0 * m
        M[n:, 0] = -1j * m * A / rho0
        M[n:, 1] = -1j * m * B / rho0
    else:
        M[n:, 0] = -1j * m * (A + B * smoothing) / rho0
    M[n:, n:] = nu * np.eye(d)
    return M


def transverse_rate(laplacian, rho0, viscosity):
    """``λ = −μ Λ/ρ0`` of a shear mode (Morris; 0 without viscosity)."""
    return viscosity * laplacian / rho0


def monaghan_viscosity(alpha, h, c, ndim):
    """The small-k kinematic viscosity of Monaghan's viscosity without its switch and without its
    regularization ``ε h²``, ``ν_AV = α h c / (2(d + 2))``, with the force ``ν (∇²v + 2∇∇·v)``
    (docs/theory/particles.md#sph-limits).  :class:`MonaghanPairs` keeps the regularization: its
    small-k viscosity is ``ν_AV`` times :func:`monaghan_regularization`."""
    return alpha * h * c / (2.0 * (ndim + 2))


def monaghan_regularization(kernel, h, ndim):
    """The factor ``R`` by which the regularization ``s² → s² + ε h²`` of Monaghan's ``μ_ij``
    (:data:`MONAGHAN_EPSILON`) lowers the fourth moment of its weight, so its small-k viscosity
    (docs/theory/particles.md#sph-limits): with ``W = −f'`` (Eq. 3) and ``∫ s W d^d s = d``,

    ``R = ∫ s³ W/(s² + ε h²) d^d s / ∫ s W d^d s = 1 − (ε h²/d) ∫ s W/(s² + ε h²) d^d s``,

    the second form by quadrature of the radial integral (no cancellation).  ``1 − ε + ε² e^ε
    E1(ε)`` for the gaussian at ``r0 = h`` in 2D (0.99041)."""
    from scipy import integrate
    if kernel.name == "spectral":
        raise ValueError("kernel 'spectral' (a delta function) has no pair weights")
    d = int(ndim)
    area = 2.0 * math.pi ** (d / 2) / math.gamma(d / 2)               # S_d
    a = MONAGHAN_EPSILON * h * h
    top = kernel.truncation(d, 1e-17) * kernel.r0
    inner = min(math.sqrt(a), top)          # the integrand's scale near 0, a breakpoint for quad
    value = sum(integrate.quad(lambda s: s ** d * float(kernel.W(s, d)) / (s * s + a),
                               lo, hi, limit=200, epsabs=0.0, epsrel=1e-12)[0]
                for lo, hi in ((0.0, inner), (inner, top)))
    return 1.0 - a * area * value / d
