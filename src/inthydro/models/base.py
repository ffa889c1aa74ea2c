"""What every fluid model shares: the conserved state and its primitives, the space of modes it
evolves in, and the rates that bound a stable time step.

The state is one float64 array ``y`` of shape ``(d+2, *grid.shape)``: the mass density ``ρ``, the
momentum density ``j = ρv`` (d components) and the total energy density ``e = ρ|v|²/2 + u(ρ, T)``
— the conserved densities of Eqs. 7–12 (docs/theory.md §1).
"""
from __future__ import annotations

import numpy as np

from .layout import dot


def velocity_and_temperature(eos, rho, j, e, v=None, T=None):
    """``v = j/ρ`` and ``T(ρ, u)`` with ``u = e − ½ j·v``: the one inverse of
    :meth:`FluidModel.conserved`, written into ``v`` and ``T`` when given."""
    v = np.divide(j, rho, out=v)
    temperature = eos.temperature(rho, e - 0.5 * dot(j, v))
    if T is None:
        return v, temperature
    T[...] = temperature
    return v, T


class FluidModel:
    """Base of :class:`~inthydro.models.integral.IntegralModel` and
    :class:`~inthydro.models.navier_stokes.NavierStokesModel`: subclasses give ``rhs(y)`` and
    ``max_wavenumber``."""

    eos = None
    transport = None
    grid = None
    transforms = None
    dealias = False
    #: the largest |k| (or |k f̂(k)|) a derivative of the model applies
    max_wavenumber: float

    @property
    def ndim(self):
        return self.grid.ndim

    # ---- state -----------------------------------------------------------------------------
    def primitives(self, y):
        """``(ρ, v, T)`` of a conserved state."""
        d = self.ndim
        rho = y[0]
        return (rho, *velocity_and_temperature(self.eos, rho, y[1:d + 1], y[d + 1]))

    def conserved(self, rho, v, T):
        """``(ρ, j, e)`` stacked, from primitives."""
        e = 0.5 * rho * np.sum(v * v, axis=0) + self.eos.internal_energy(rho, T)
        return np.concatenate([rho[None], rho * v, e[None]])

    def fields(self, y):
        """``{name: array}`` of the output fields: ``rho``, ``vx…``, ``T``, ``p`` and ``e``."""
        rho, v, T = self.primitives(y)
        out = {"rho": rho}
        out.update({f"v{ax}": v[a] for a, ax in enumerate(self.grid.axes)})
        out.update(T=T, p=self.eos.pressure(rho, T), e=y[self.ndim + 1])
        return out

    def totals(self, y):
        """``∫ ρ, ∫ j, ∫ e`` over the box (cell sums times the cell volume)."""
        return y.reshape(y.shape[0], -1).sum(axis=1) * self.grid.cell_volume

    def project(self, y):
        """``y`` on the modes the model evolves: without the Nyquist modes of the grid's even axes
        (docs/theory.md §5) and, when dealiased, on the 2/3-rule modes.  A new array."""
        if self.dealias:
            F = self.transforms
            return F.inverse(F.forward(y) * self.grid.dealias_mask)
        return self.grid.remove_nyquist(np.array(y, dtype=np.float64))

    # ---- time-step limits ------------------------------------------------------------------
    def rates(self, y):
        """Upper bounds of the three rates that limit an explicit step, at state ``y``:

        ``acoustic``  ``max(|v| + c) k_max``,
        ``viscous``   ``max((4/3 η + ζ)/ρ) k_max²`` (also bounds the shear rate ``η k²/ρ``),
        ``thermal``   ``max(κ / (ρ c_v)) k_max²``,

        with ``k_max`` = :attr:`max_wavenumber` — for the integral model the effective
        ``|k f̂(k)|`` of docs/theory.md §6, so that a wide kernel permits a longer step."""
        rho, v, T = self.primitives(y)
        k = self.max_wavenumber
        speed = np.sqrt(np.sum(v * v, axis=0)) + self.eos.sound_speed(rho, T)
        tr = self.transport
        nu = (4.0 / 3.0 * tr.eta(rho, T) + tr.zeta(rho, T)) / rho
        chi = tr.kappa(rho, T) / (rho * self.eos.cv)
        return {"acoustic": float(np.max(speed)) * k,
                "viscous": float(np.max(nu)) * k * k,
                "thermal": float(np.max(chi)) * k * k}

    def bad_state(self, y):
        """None for a state with finite values, ``ρ > 0``, ``T > 0`` and admitted by the equation
        of state (a real sound speed: :meth:`~inthydro.fluid.eos.EquationOfState.violation`);
        otherwise a short description of the first offending point: ``(what, index)``."""
        finite = np.isfinite(y)
        if not finite.all():
            comp, *index = np.argwhere(~finite)[0]
            names = ["rho"] + [f"j{ax}" for ax in self.grid.axes] + ["e"]
            return f"{names[comp]} = {y[(comp, *index)]}", tuple(index)
        rho = y[0]
        if (rho <= 0).any():
            index = tuple(np.argwhere(rho <= 0)[0])
            return f"rho = {rho[index]:.6g}", index
        T = self.primitives(y)[2]
        if not np.isfinite(T).all() or (T <= 0).any():
            index = tuple(np.argwhere(~(T > 0))[0])
            return f"T = {T[index]:.6g}", index
        return self.eos.violation(rho, T)
