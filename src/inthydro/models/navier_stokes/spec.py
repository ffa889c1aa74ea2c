"""``model.equations = "navier-stokes"``: the spectral Navier–Stokes–Fourier reference (Eqs. 7–9,
:class:`~.model.NavierStokesModel`), which has no kernel."""
from __future__ import annotations

from ..registry import ModelSpec, register_model
from .model import NavierStokesModel

SPEC = register_model(ModelSpec(
    name="navier-stokes",
    build=lambda ctx: NavierStokesModel(ctx.grid, ctx.eos, ctx.transport,
                                        transforms=ctx.transforms, dealias=ctx.dealias,
                                        isothermal=ctx.state.temperature),
    work_fields=lambda ctx: NavierStokesModel.batch_fields(ctx.ndim, ctx.transport_m,
                                                           ctx.state.energy),
    noise_fields=lambda ctx: 0,
    fft_count=lambda model, random=False: model.fft_count(),
    uses_kernel=False,
    noises=("interpolant",)))
