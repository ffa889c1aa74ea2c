"""``model.equations = "integral"``: the paper's integral laws (Eqs. 10–12) through the
interpolant of the case's kernel (:class:`~.model.IntegralModel`)."""
from __future__ import annotations

from ..registry import ModelSpec, register_model
from .model import BatchLayout, IntegralModel

#: The equilibrium cell rms of δρ/ρ0 above which ``rk3-stochastic`` biases this model's all-k
#: static structure factors by more than 1 % (S_TT first; analysis/nonlinear_excess.py on the
#: shipped equilibrium_fluctuations_2d, its record analysis/records/nonlinear_excess.nc,
#: docs/results.md): a stochastic stepper that is not the exact linear update warns above it
NONLINEAR_LEVEL = 0.016


def _layout(ctx, random=False):
    return BatchLayout(ctx.ndim, ctx.eos_m, ctx.transport_m, ctx.state.energy, random=random)


SPEC = register_model(ModelSpec(
    name="integral",
    build=lambda ctx: IntegralModel(ctx.interpolant, ctx.eos, ctx.transport,
                                    isothermal=ctx.state.temperature),
    work_fields=lambda ctx: _layout(ctx).fields(ctx.dealias),
    noise_fields=lambda ctx: _layout(ctx, random=True).fields(ctx.dealias),
    fft_count=lambda model, random=False: model.fft_count(random),
    noises=("interpolant", "pair"),
    nonlinear_level=NONLINEAR_LEVEL))
