"""What every fluid model shares: the conserved state and its primitives, the space of modes it
evolves in, and the rates that bound a stable time step.

The state is one float64 array ``y``: ``(ρ, j, e)`` of shape ``(d+2, *grid.shape)`` — the mass
density ``ρ``, the momentum density ``j = ρv`` (d components) and the total energy density
``e = ρ|v|²/2 + u(ρ, T)``, the conserved densities of Eqs. 7–12
(docs/theory/interpolant.md#notation) — or, for an isothermal model, ``(ρ, j)`` of shape
``(d+1, *grid.shape)``; :class:`~.state.StateLayout` (a model's :attr:`FluidModel.state`) is the one
place that knows which.
"""
from __future__ import annotations

import numpy as np

from .state import StateLayout


class FluidModel:
    """Base of :class:`~inthydro.models.integral.IntegralModel` and
    :class:`~inthydro.models.navier_stokes.NavierStokesModel`: subclasses give ``rhs(y)`` and
    ``max_wavenumber``, and set ``_state`` (a :class:`~.state.StateLayout`; with the energy
    equation when they do not)."""

    eos = None
    transport = None
    grid = None
    transforms = None
    dealias = False
    #: the largest |k| (or |k f̂(k)|) a derivative of the model applies
    max_wavenumber: float
    #: the effective wavevector ``m(k)`` of the model's derivative, ``∂_a → i m_a(k)``:
    #: ``(d, *grid.spectral_shape)``, ``k f̂(k)`` for the integral model, ``k`` for the reference
    wavevectors: np.ndarray
    #: whether the per-mode linearization of :mod:`inthydro.models.linear` (the linearized
    #: Eqs. 10–12 with the model's ``wavevectors``) is the model's own: what the exponential
    #: integrators, the linear fluctuations and the exact update stand on
    linear_modes = True
    #: a scheme's once-a-step operation (a remap of the state, not a rate: GTVF's density
    #: correction) is applied by :meth:`remap` at every multiple of this time; None: none
    remap_interval = None

    def remap(self, y):
        """The state after the scheme's once-a-step operation (none here)."""
        return y

    @property
    def ndim(self):
        return self.grid.ndim

    @property
    def state(self):
        """The :class:`~.state.StateLayout` of the model's states."""
        layout = self.__dict__.get("_state")
        if layout is None:
            layout = self._state = StateLayout(self.ndim)
        return layout

    @property
    def energy(self):
        """Whether the model has an energy equation (else it is isothermal)."""
        return self.state.energy

    # ---- state -----------------------------------------------------------------------------
    def primitives(self, y):
        """``(ρ, v, T)`` of a conserved state (T the fixed T0 everywhere when isothermal)."""
        return (y[0], *self.state.velocity_and_temperature(self.eos, y))

    def conserved(self, rho, v, T):
        """``(ρ, j, e)`` (or ``(ρ, j)`` when isothermal) stacked, from primitives."""
        return self.state.conserved(self.eos, rho, v, T)

    def field_names(self):
        """The names of :meth:`fields`, in order."""
        return (["rho"] + [f"v{ax}" for ax in self.grid.axes] + ["T", "p"]
                + (["e"] if self.energy else []))

    def fields(self, y):
        """``{name: array}`` of the output fields: ``rho``, ``vx…``, ``T``, ``p`` and, with the
        energy equation, ``e`` (an isothermal model has no energy density: T is T0 and
        ``p = P(ρ, T0)``)."""
        rho, v, T = self.primitives(y)
        out = {"rho": rho}
        out.update({f"v{ax}": v[a] for a, ax in enumerate(self.grid.axes)})
        out.update(T=T, p=self.eos.pressure(rho, T))
        if self.energy:
            out["e"] = self.state.energy_of(y)
        return out

    def totals(self, y):
        """``∫ ρ, ∫ j[, ∫ e]`` over the box (cell sums times the cell volume; over every
        rank's block on a distributed grid)."""
        return self.grid.layout.sum(y.reshape(y.shape[0], -1).sum(axis=1)) * self.grid.cell_volume

    def project(self, y):
        """``y`` on the modes the model evolves: without the Nyquist modes of the grid's even axes
        (docs/theory/laws.md#nyquist) and, when dealiased, on the 2/3-rule modes.  A new array."""
        if self.dealias:
            F = self.transforms
            return F.inverse(F.forward(y) * self.grid.dealias_mask)
        return self.grid.remove_nyquist(np.array(y, dtype=np.float64))

    # ---- time-step limits ------------------------------------------------------------------
    #: the fused kernels' arguments, where a model has them and they apply (None: the numpy path)
    _kernel = None
    #: the interpolant a model's gradients go through (None: a model without a kernel)
    interp = None

    @property
    def fused(self):
        """Whether :meth:`rhs` runs the fused kernels (:mod:`.fused`), with or without random
        fluxes (the models that have them keep their arguments in ``_kernel``)."""
        return self._kernel is not None

    def random_batch(self):
        """Where a fluctuating evaluation's random fluxes ``(Σ, Q)`` can be written into the
        model's own forward batch (saving their copy), or None: the model has no such batch
        (the integral model has, :meth:`~.integral.IntegralModel.random_batch`)."""
        return None

    def rates(self, y):
        """Upper bounds of the three rates that limit an explicit step, at state ``y``:

        ``acoustic``  ``max(|v| + c) k_max`` (c the isothermal ``c_T`` when isothermal),
        ``viscous``   ``max((4/3 η + ζ)/ρ) k_max²`` (also bounds the shear rate ``η k²/ρ``),
        ``thermal``   ``max(κ / (ρ c_v)) k_max²`` (not there when isothermal: no heat current),

        with ``k_max`` = :attr:`max_wavenumber` — for the integral model the effective ``|k f̂(k)|``
        of docs/theory/laws.md#linear-modes, so that a wide kernel permits a longer step."""
        rho, v, T = self.primitives(y)
        k = self.max_wavenumber
        speed = np.sqrt(np.sum(v * v, axis=0)) + self.eos.sound_speed(rho, T)
        tr = self.transport
        nu = (4.0 / 3.0 * tr.eta(rho, T) + tr.zeta(rho, T)) / rho
        local = [np.max(speed), np.max(nu)]
        if self.energy:
            chi = tr.kappa(rho, T) / (rho * self.eos.cv)
            local.append(np.max(chi))
        # one reduction over the ranks: every rank takes the same step
        top = [float(x) for x in self.grid.layout.max(np.array(local, dtype=np.float64))]
        rates = {"acoustic": top[0] * k, "viscous": top[1] * k * k}
        if self.energy:
            rates["thermal"] = top[2] * k * k
        return rates

    def bad_state(self, y):
        """None for a state with finite values, ``ρ > 0``, ``T > 0`` and admitted by the equation
        of state (a real sound speed: :meth:`~inthydro.fluid.eos.EquationOfState.violation`);
        otherwise a short description of the first offending point: ``(what, index)``, the
        index global (on a distributed grid, the first over every rank's block, on every rank)."""
        return self.grid.layout.first(self._bad_point(y))

    def _bad_point(self, y):
        """:meth:`bad_state` on this process's block: ``(key, what, local index)`` or None,
        ``key`` ordering the checks as :meth:`bad_state` makes them (and the state's components
        within the first)."""
        finite = np.isfinite(y)
        if not finite.all():
            comp, *index = np.argwhere(~finite)[0]
            names = self.state.names(self.grid.axes)
            return (0, int(comp)), f"{names[comp]} = {y[(comp, *index)]}", tuple(index)
        rho = y[0]
        if (rho <= 0).any():
            index = tuple(np.argwhere(rho <= 0)[0])
            return (1, 0), f"rho = {rho[index]:.6g}", index
        T = self.primitives(y)[2]
        if not np.isfinite(T).all() or (T <= 0).any():
            index = tuple(np.argwhere(~(T > 0))[0])
            return (2, 0), f"T = {T[index]:.6g}", index
        found = self.eos.violation(rho, T)
        return None if found is None else ((3, 0), *found)
