"""``model.equations = "integral"``: the paper's integral laws (Eqs. 10–12) through the
interpolant of the case's kernel (:class:`~.model.IntegralModel`)."""
from __future__ import annotations

from ...keys import choice
from ..registry import ModelSpec, register_model
from .hamiltonian import HamiltonianModel, hamiltonian_refusal
from .model import BatchLayout, IntegralModel

#: The equilibrium cell rms of δρ/ρ0 above which ``rk3-stochastic`` biases this model's all-k
#: static structure factors by more than 1 % (S_TT first; analysis/nonlinear_excess.py on the
#: shipped equilibrium_fluctuations_2d, its record analysis/records/nonlinear_excess.nc,
#: docs/results.md): a stochastic stepper that is not the exact linear update warns above it
NONLINEAR_LEVEL = 0.016


#: the ``[integral]`` section: ``form``, the pair form of Eqs. 10–11 (every model) or its
#: reversible part in Hamiltonian form (isothermal; docs/theory/fluctuations.md#finite-amplitude)
SECTION = {"form": ("pairs", choice("pairs", "hamiltonian"))}


def _hamiltonian(case):
    """Whether the resolved case runs the Hamiltonian form."""
    return case["integral"]["form"] == "hamiltonian"


def _check(case, state):
    """``form = "hamiltonian"`` is refused where it does not apply: with the energy equation or
    the pair noise here; a pressure that is not ``c ρ + const`` and state-dependent viscosities
    by :func:`_fields` (:func:`~.hamiltonian.hamiltonian_refusal`)."""
    if not _hamiltonian(case):
        return []
    if state.energy:
        raise ValueError("integral.form='hamiltonian': needs model.energy=false (the Hamiltonian "
                         "form is written for the isothermal laws)")
    if case["fluctuations"]["enabled"] and case["fluctuations"]["noise"] != "interpolant":
        raise ValueError(f"fluctuations.noise={case['fluctuations']['noise']!r}: "
                         "integral.form='hamiltonian' takes noise = 'interpolant'")
    return []


def _build(ctx):
    if _hamiltonian(ctx.case):
        return HamiltonianModel(ctx.interpolant, ctx.eos, ctx.transport, ctx.state.temperature)
    return IntegralModel(ctx.interpolant, ctx.eos, ctx.transport, isothermal=ctx.state.temperature)


def _layout(ctx, random=False):
    return BatchLayout(ctx.ndim, ctx.eos_m, ctx.transport_m, ctx.state.energy, random=random)


def _fields(ctx, random):
    """Grid fields of one evaluation (the memory estimate, before anything is allocated).  The
    Hamiltonian form's fluid is refused here, the first call that holds the fluid as the model
    will (``_check`` sees the case and the state layout only)."""
    if _hamiltonian(ctx.case):
        refusal = hamiltonian_refusal(ctx.eos_m, ctx.transport_m)
        if refusal:
            raise ValueError(refusal)
        return HamiltonianModel.batch_fields(ctx.ndim, random)
    return _layout(ctx, random).fields(ctx.dealias)


SPEC = register_model(ModelSpec(
    name="integral",
    build=_build,
    work_fields=lambda ctx: _fields(ctx, False),
    noise_fields=lambda ctx: _fields(ctx, True),
    section=SECTION,
    check=_check,
    fft_count=lambda model, random=False: model.fft_count(random),
    noises=("interpolant", "pair"),
    # the pair form's measured level; the Hamiltonian form keeps its Gibbs measure (none)
    nonlinear_level=lambda case: None if _hamiltonian(case) else NONLINEAR_LEVEL))
