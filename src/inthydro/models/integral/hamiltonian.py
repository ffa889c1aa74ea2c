"""The isothermal integral laws with their reversible part in Hamiltonian form
(``[integral] form = "hamiltonian"``, docs/theory/fluctuations.md#finite-amplitude).

The pair form of Eqs. 10–11 conserves mass and momentum exactly, but its reversible (Euler) part
neither conserves the free energy ``H = Σ ΔV [ρ ψ(ρ) + |j|²/(2ρ)]`` nor preserves phase-space volume
in ``(ρ, j)`` once the fields' products no longer commute with the interpolant: the Gibbs measure
``exp(−H/k_B T0)`` is then not stationary, and a fluctuating run leaves it by an amount that grows
with k_B (docs/results.md, ``finite_amplitude``).  Written with the interpolant ``D = I`` as the
derivative of the Lie–Poisson bracket of a barotropic fluid (Morrison & Greene, Phys. Rev. Lett.
45, 790, 1980), with ``φ = δH/δρ = μ(ρ) − |v|²/2`` and ``v = δH/δj``,

    ∂_t ρ   = −D·j
    ∂_t j_a = −ρ D_a φ − D_b(j_a v_b) − j_b D_a v_b   + D_b(η σ_ab + ζ δ_ab θ) + D_b Σ_ab

(``μ`` the chemical potential, ``dμ = dP/ρ``: ``c ln ρ`` for ``P = c ρ + const``), the reversible
part is antisymmetric for any antisymmetric ``D``: ``dH/dt = 0`` and its phase-space divergence is
0, both exactly (``D`` has a zero diagonal), state by state.  To lowest order it is the pair form
(``ρ∇μ = ∇P`` and ``ρ∇(v²/2) = j_b ∇v_b`` in the continuum): the linearization, every linear mode,
the noise's fluctuation–dissipation balance and the linear structure factors are the pair form's.
The viscous force and the random stress are those of the fluctuating pair form with constant
η, ζ, whose noise is additive: with ``v = δH/δj`` the viscous force is ``−M δH/δj`` for the
constant metric ``M`` whose square root the noise is, so the Gibbs measure is stationary under
the whole dynamics (no thermal drift: ``M`` does not depend on the state).

``ρ D φ`` is not a divergence, so momentum is not conserved by the bracket itself; the tendency
of j is projected on zero mean (its k = 0 mode removed, a uniform force), which restores exact
conservation of j and leaves H's conservation broken only at fourth order in the fluctuations.
Mass is conserved exactly (``−D·j`` has no k = 0 mode).  Isothermal (no energy equation),
barotropic ``P = c ρ + const`` (the ideal gas at T0, the linear law) and constant η, ζ only.

Transforms per evaluation: forward ``2d + 1 + d²`` (ρu, u, φ, ``j_a u_b``; ``u = v`` on the
evolved modes, :meth:`HamiltonianModel.rhs`) — 9 in 2D — plus ``d(d+1)/2`` for a random stress;
inverse ``1 + 2d + d²`` (``D·(ρu)``, ``D φ``, ``D u``, the divergence of the momentum and viscous
fluxes) — 9 in 2D; dealiased, ``2(d + 1)`` more each way (the 2/3-rule projections of u, φ and
the tendency, each a transform there and back).
"""
from __future__ import annotations

import numpy as np

from ..base import FluidModel
from ..layout import Slots, symmetric_pairs
from ..state import StateLayout


class HamiltonianModel(FluidModel):
    """Right-hand side ``d/dt (ρ, j)`` of the module doc's equations.

    Parameters
    ----------
    interpolant : :class:`~inthydro.Interpolant` (the derivative ``D``)
    eos : the equation of state, held at ``temperature`` (its one term ``g = c ρ + const``)
    transport : constant η, ζ (κ is not used: no energy equation)
    temperature : the fixed T0
    conserve_momentum : remove the mean of j's tendency (the default; False leaves the bracket
        itself, whose H and phase-space volume are conserved exactly and momentum is not)
    """

    linear_modes = True

    def __init__(self, interpolant, eos, transport, temperature, conserve_momentum=True):
        self.interp = interpolant
        self.grid = interpolant.grid
        self.transforms = interpolant.transforms
        self._state = StateLayout(self.grid.ndim, temperature)
        self.eos, self.transport = self._state.fluid(eos, transport)
        refuse = hamiltonian_refusal(self.eos, self.transport)
        if refuse:
            raise ValueError(refuse)
        self._c = self.eos.pressure_terms[0].g_per_density
        self.dealias = interpolant.dealias
        self.max_wavenumber = interpolant.max_wavenumber
        #: ``m(k)`` of the derivative, the pair form's: ``(d, *spectral_shape)``
        self.wavevectors = interpolant.multiplier.imag
        d = self.ndim
        self._pairs, self._index = symmetric_pairs(d)
        self._layouts = {random: self.batches(d, random) for random in (False, True)}
        self._laplacian = np.sum(interpolant.multiplier ** 2, axis=0).real
        self.conserve_momentum = bool(conserve_momentum)

    @staticmethod
    def batches(d, random=False):
        """``(forward, inverse)`` :class:`~inthydro.models.layout.Slots` of one evaluation."""
        fwd, inv = Slots(), Slots()
        fwd.add("rho_u", d)
        fwd.add("u", d)
        fwd.add("phi")
        fwd.add("ju", d, d)
        if random:
            fwd.add("Sig", d * (d + 1) // 2)
        inv.add("div")
        inv.add("Dphi", d)
        inv.add("Du", d, d)
        inv.add("F", d)
        return fwd, inv

    @classmethod
    def batch_fields(cls, d, random=False):
        """Grid fields of one evaluation's batches and its tendency (the memory estimate)."""
        fwd, inv = cls.batches(d, random)
        return fwd.size + inv.size + d + 1

    def __repr__(self):
        return f"HamiltonianModel({self.interp!r}, {self.eos!r}, {self.transport!r})"

    def gradient(self, a):
        """The model's gradient of a scalar field: the interpolant ``I[a]``."""
        return self.interp.grad(a)

    def fft_count(self, random=False):
        """``{"forward": n, "inverse": m}`` transforms per :meth:`rhs` call; dealiased, the
        projections of u, φ and the tendency on the 2/3-rule modes add ``2(d + 1)`` each way."""
        fwd, inv = self._layouts[random]
        extra = 2 * (self.ndim + 1) if self.dealias else 0
        return {"forward": fwd.size + extra, "inverse": inv.size + extra}

    def chemical_potential(self, rho):
        """``μ(ρ) = c ln ρ``, ``dμ = dP/ρ`` for ``P = c ρ + const`` (up to a constant, which no
        gradient sees)."""
        return self._c * np.log(rho)

    def free_energy(self, y):
        """``H = Σ ΔV [c ρ ln ρ + |j|²/(2ρ)]``, the Hamiltonian (``ρ ψ = c ρ ln ρ`` up to a term
        linear in ρ, which conserved mass leaves constant); its Gibbs measure is
        ``exp(−H/k_B T0)`` on ``(ρ, j)``."""
        rho, j = y[0], y[1:]
        h = self._c * rho * np.log(rho) + 0.5 * np.sum(j * j, axis=0) / rho
        return float(self.grid.layout.sum(np.array([h.sum()]))[0]) * self.grid.cell_volume

    def rhs(self, y, random=None, out=None):
        """The module doc's tendency at state ``y`` (``random = (Σ, Q)``: a random stress, full
        ``(d, d, *shape)`` or by independent components, joins the viscous flux; Q is ignored,
        there is no energy equation), on the model's modes, j's tendency with zero mean.

        The bracket takes the gradients of H on the model's modes, ``u = P v`` and ``P φ`` (P the
        projection of :meth:`project`), and its result is projected: ``P J(y) P ∇H`` is
        antisymmetric and divergence-free on the evolved modes as ``J(y)`` is on all (P and D
        are even and odd Fourier multipliers); with no Nyquist mode (odd axes) ``u = v``."""
        I, d = self.interp, self.ndim
        M = I.multiplier
        rho, j = y[0], y[1:d + 1]
        stress = None if random is None else random[0]
        fwd, inv = self._layouts[stress is not None]
        fin = np.empty((fwd.size,) + self.grid.local_shape)
        f = lambda name: fwd.view(fin, name)  # noqa: E731
        v = j / rho
        u = f("u")
        u[...] = self.project(v)
        np.multiply(rho, u, out=f("rho_u"))
        f("phi")[...] = self.project(self.chemical_potential(rho) - 0.5 * np.sum(v * v, axis=0))
        ju = f("ju")
        for a in range(d):
            for b in range(d):
                np.multiply(j[a], u[b], out=ju[a, b])
        if stress is not None:
            sig = f("Sig")
            if stress.ndim == self.grid.ndim + 1:
                np.copyto(sig, stress)
            else:
                for n, (a, b) in enumerate(self._pairs):
                    np.copyto(sig[n], stress[a, b])
        hat = I.forward(fin)
        h = lambda name: fwd.view(hat, name)  # noqa: E731
        back = np.empty((inv.size,) + self.grid.local_spectral_shape, dtype=complex)
        g = lambda name: inv.view(back, name)  # noqa: E731
        uhat, juhat = h("u"), h("ju")
        np.negative(I.div_hat(h("rho_u")), out=g("div"))
        I.grad_hat(h("phi"), out=g("Dphi"))
        np.multiply(M[:, None], uhat[None], out=g("Du"))            # Du[a, b] = D_a u_b
        tr = self.transport
        theta = I.div_hat(uhat)
        F = g("F")
        for a in range(d):                  # D_b(−j_a u_b + η σ_ab + ζ δ_ab θ + Σ_ab)
            F[a] = tr.viscosity * self._laplacian * uhat[a]
            F[a] += (tr.viscosity / 3.0 + tr.bulk_viscosity) * M[a] * theta
            for b in range(d):
                F[a] -= M[b] * juhat[a, b]
                if stress is not None:
                    F[a] += M[b] * h("Sig")[self._index[a, b]]
        got = I.inverse(back)
        r = lambda name: inv.view(got, name)  # noqa: E731
        tendency = np.empty(y.shape)
        tendency[0] = r("div")
        Du = r("Du")
        for a in range(d):                                  # − ρ D_a φ − j_b D_a u_b + F_a
            tendency[1 + a] = r("F")[a] - rho * r("Dphi")[a] - np.sum(j * Du[a], axis=0)
        tendency = self._project(tendency)
        if out is None:
            return tendency
        np.copyto(out, tendency)
        return out

    def _project(self, out):
        """On the model's modes (:meth:`project`), j's tendency less its mean: the uniform part
        of ``ρ D φ + j_b D v_b``, which is not a divergence (the module doc)."""
        out = self.project(out)
        if not self.conserve_momentum:
            return out
        totals = self.grid.layout.sum(out[1:].reshape(self.ndim, -1).sum(axis=1))
        out[1:] -= (totals / self.grid.size).reshape((self.ndim,) + (1,) * self.ndim)
        return out

    def random_flux_tendency(self, v, stress, heat=None):
        """The tendency of a random stress ``Σ`` (``(d, d, *shape)``): ``D_b Σ_ab`` on j, as in
        :meth:`rhs` (heat is ignored: no energy equation)."""
        I, d = self.interp, self.ndim
        out = np.zeros((d + 1,) + self.grid.local_shape)
        out[1:] = I.div_tensor(np.asarray(stress))
        return self.project(out)


def hamiltonian_refusal(eos, transport):
    """Why ``[integral] form = "hamiltonian"`` does not apply to this (isothermal) fluid, or None:
    it needs ``P = c ρ + const`` (its μ = c ln ρ) and constant η, ζ (a constant metric)."""
    terms = eos.pressure_terms
    if len(terms) != 1 or terms[0].g_per_density is None or terms[0].h is not None:
        return (f"integral.form='hamiltonian': needs a pressure c*rho + const at T0 (the ideal "
                f"gas or the linear law), not {type(getattr(eos, 'eos', eos)).__name__}")
    if not (transport.eta_law.constant and transport.zeta_law.constant):
        return ("integral.form='hamiltonian': needs constant fluid.viscosity and "
                "fluid.bulk_viscosity (a constant noise metric)")
    return None
