"""Transport coefficients η, ζ, κ of the viscous-stress (Eq. 16) and heat-current (Eq. 18)
kernels, each with its own law in ρ and T (docs/theory/laws.md#integral-laws), e.g.::

    c(ρ, T) = c_ref (ρ/ρ_ref)^a (T/T_ref)^b

A law is split into its value ``c_ref`` and its *shape* (here ``(ρ/ρ_ref)^a (T/T_ref)^b``): laws
with the same shape are proportional, so a right-hand side transforms that shape once for all of
them.  The models read a law only through ``value``, ``constant``, ``shape_key``,
``shape(ρ, T)``, ``__call__`` and ``at_temperature`` (:class:`PowerLaw`'s).

The shapes a case can name (``fluid.<coefficient>_law``) are registered here
(:func:`register_law`, :data:`LAWS`), each with the ``[fluid]`` keys of its parameters
(``params``: a shared key for every coefficient and ``<coefficient>_<key>`` for one), so that a
new shape is one class in this module: the case schema (:func:`case_keys`) and the build
(:func:`transport_from_case`) take it from the registry.
"""
from __future__ import annotations

from .._checks import finite_number
from ..keys import OPTIONAL, choice, positive, real

#: the coefficients of the transport laws, by their case keys (``fluid.viscosity``, ...)
COEFFICIENTS = ("viscosity", "bulk_viscosity", "conductivity")

#: the registered law shapes by their case name (:func:`register_law`), in registration order
LAWS: dict[str, type] = {}


def register_law(cls):
    """Class decorator: make a law shape available to cases by its ``name``, with its ``params``
    (``{key: (default, converter)}``, a default of None: required when the law is chosen)."""
    if cls.name in LAWS:
        raise ValueError(f"transport law {cls.name!r} is registered twice")
    LAWS[cls.name] = cls
    return cls


@register_law
class PowerLaw:
    """``c_ref (ρ/ρ_ref)^a (T/T_ref)^b``; ``a = b = 0`` is the constant ``c_ref``."""

    name = "power"
    #: its parameters' ``[fluid]`` keys (module doc): b and a, 0 (constant) unless given
    params = {"temperature_exponent": (0.0, real), "density_exponent": (0.0, real)}

    def __init__(self, value=0.0, density_exponent=0.0, temperature_exponent=0.0,
                 reference_density=1.0, reference_temperature=1.0, name="value"):
        self.value = finite_number(name, value, at_least=0)
        self.density_exponent = finite_number("density_exponent", density_exponent)
        self.temperature_exponent = finite_number("temperature_exponent", temperature_exponent)
        self.reference_density = finite_number("reference_density", reference_density, above=0)
        self.reference_temperature = finite_number("reference_temperature", reference_temperature,
                                                   above=0)

    def __repr__(self):
        return (f"PowerLaw({self.value}, density_exponent={self.density_exponent}, "
                f"temperature_exponent={self.temperature_exponent}, "
                f"reference_density={self.reference_density}, "
                f"reference_temperature={self.reference_temperature})")

    @property
    def constant(self) -> bool:
        """No dependence on the state (or identically zero): no gradient to take."""
        return self.value == 0.0 or self.density_exponent == self.temperature_exponent == 0.0

    @property
    def shape_key(self):
        """Equal for proportional laws; None for a constant one."""
        if self.constant:
            return None
        return (self.density_exponent, self.temperature_exponent, self.reference_density,
                self.reference_temperature)

    def shape(self, rho, T):
        """``(ρ/ρ_ref)^a (T/T_ref)^b`` (1.0 for a constant law)."""
        if self.constant:
            return 1.0
        out = 1.0
        if self.density_exponent:
            out = (rho / self.reference_density) ** self.density_exponent
        if self.temperature_exponent:
            out = out * (T / self.reference_temperature) ** self.temperature_exponent
        return out

    def __call__(self, rho, T):
        return self.value * self.shape(rho, T)

    def at_temperature(self, T):
        """The law held at the fixed temperature ``T``: ``(T/T_ref)^b`` folded into the value,
        the density dependence kept (constant when ``a = 0``)."""
        factor = (T / self.reference_temperature) ** self.temperature_exponent
        return PowerLaw(self.value * factor, self.density_exponent, 0.0, self.reference_density,
                        self.reference_temperature)

    @classmethod
    def from_params(cls, value, params, reference_density, reference_temperature, name):
        """The law of a case: ``params`` the values of :attr:`params` for this coefficient."""
        return cls(value, params["density_exponent"], params["temperature_exponent"],
                   reference_density, reference_temperature, name=name)


@register_law
class Sutherland:
    """Sutherland's law, ``c_ref (T/T_ref)^{3/2} (T_ref + S)/(T + S)`` (Sutherland, Phil. Mag.
    36, 507, 1893; Chapman & Cowling, *The Mathematical Theory of Non-uniform Gases*, §12.3):
    the viscosity (and conductivity) of a dilute gas of weakly attracting molecules, S the
    Sutherland temperature (110.4 K for air, with η_ref = 1.716e-5 Pa s at T_ref = 273.15 K;
    White, *Viscous Fluid Flow*, Table 1-2); no dependence on ρ.  Laws with the same S and
    T_ref are proportional (one shape)."""

    name = "sutherland"
    #: its parameter: S, required when a coefficient uses the law (``sutherland_temperature``,
    #: or ``<coefficient>_sutherland_temperature`` for one)
    params = {"sutherland_temperature": (None, positive)}

    def __init__(self, value=0.0, sutherland_temperature=1.0, reference_temperature=1.0,
                 name="value"):
        self.value = finite_number(name, value, at_least=0)
        self.sutherland_temperature = finite_number("sutherland_temperature",
                                                    sutherland_temperature, above=0)
        self.reference_temperature = finite_number("reference_temperature", reference_temperature,
                                                   above=0)

    def __repr__(self):
        return (f"Sutherland({self.value}, sutherland_temperature={self.sutherland_temperature}, "
                f"reference_temperature={self.reference_temperature})")

    @property
    def constant(self) -> bool:
        """Identically zero: a Sutherland law of any S depends on T."""
        return self.value == 0.0

    @property
    def shape_key(self):
        """Equal for proportional laws (the same S and T_ref); None when zero."""
        if self.constant:
            return None
        return ("sutherland", self.sutherland_temperature, self.reference_temperature)

    def shape(self, rho, T):
        """``(T/T_ref)^{3/2} (T_ref + S)/(T + S)`` (1.0 when zero)."""
        if self.constant:
            return 1.0
        S, T_ref = self.sutherland_temperature, self.reference_temperature
        return (T / T_ref) ** 1.5 * ((T_ref + S) / (T + S))

    def __call__(self, rho, T):
        return self.value * self.shape(rho, T)

    def at_temperature(self, T):
        """The law held at the fixed temperature ``T``: the constant ``c(T)``."""
        return PowerLaw(self.value * self.shape(None, T), reference_temperature=T)

    @classmethod
    def from_params(cls, value, params, reference_density, reference_temperature, name):
        """The law of a case: S from ``params``, T_ref the case's ``reference_temperature``."""
        return cls(value, params["sutherland_temperature"], reference_temperature, name=name)


def case_keys():
    """The ``[fluid]`` keys of the transport laws: ``(shared, own, derived)``, each key mapped
    to ``(default, converter)``.  ``shared``: every law's parameter keys, for all coefficients;
    ``own``: per coefficient its ``<coefficient>_<key>`` overrides, then ``<coefficient>_law``
    (absent: ``power``); ``derived`` maps an override to the shared key whose value it takes
    when not given."""
    shared, own, derived = {}, {}, {}
    params = [(key, spec) for law in LAWS.values() for key, spec in law.params.items()]
    for key, (default, convert) in params:
        shared.setdefault(key, (OPTIONAL if default is None else default, convert))
    for c in COEFFICIENTS:
        for key, (_, convert) in params:
            own[f"{c}_{key}"] = (OPTIONAL, convert)
            derived[f"{c}_{key}"] = key
    for c in COEFFICIENTS:
        own[f"{c}_law"] = (OPTIONAL, choice(*LAWS))
    return shared, own, derived


def transport_from_case(fc):
    """η, ζ, κ of a resolved ``[fluid]`` section: each coefficient's law
    (``<coefficient>_law``, :data:`LAWS`) with its parameters (``<coefficient>_<key>``, else the
    shared ``<key>``).  A parameter the law needs and the case does not give is refused, naming
    the key, and so is a coefficient's own parameter of a law it does not use (one that differs
    from the shared value: a setting that would be ignored)."""
    laws = {}
    for c in COEFFICIENTS:
        chosen = fc.get(f"{c}_law", "power")
        for other in LAWS.values():
            if other.name == chosen:
                continue
            for key in other.params:
                own = fc.get(f"{c}_{key}")       # the shared value where not given (schema)
                if key not in LAWS[chosen].params and own is not None and own != fc.get(key):
                    raise ValueError(f"fluid.{c}_{key}={own!r}: read only by {c}_law = "
                                     f"{other.name!r}, not {chosen!r}")
        params = {}
        for key in LAWS[chosen].params:
            value = fc.get(f"{c}_{key}", fc.get(key))
            if value is None:
                raise ValueError(f"fluid.{c}_{key}: missing ({c}_law = {chosen!r} needs it, or "
                                 f"the shared fluid.{key})")
            params[key] = value
        laws[c] = LAWS[chosen].from_params(fc[c], params, fc["reference_density"],
                                           fc["reference_temperature"], c)
    return Transport(**laws)


class Transport:
    """η (``viscosity``), ζ (``bulk_viscosity``) and κ (``conductivity``).

    Each may be a number or a law (:class:`PowerLaw`, :class:`Sutherland`, :data:`LAWS`); a
    number takes the shared exponents and
    references given here (``Transport(0.02, conductivity=0.03, temperature_exponent=0.7)`` is
    η, κ ∝ T^0.7)."""

    def __init__(self, viscosity=0.0, bulk_viscosity=0.0, conductivity=0.0,
                 temperature_exponent=0.0, reference_temperature=1.0, density_exponent=0.0,
                 reference_density=1.0):
        shared = dict(density_exponent=density_exponent, temperature_exponent=temperature_exponent,
                      reference_density=reference_density,
                      reference_temperature=reference_temperature)

        def law(name, value):
            if isinstance(value, tuple(LAWS.values())):
                return value
            return PowerLaw(value, name=name, **shared)

        self.eta_law = law("viscosity", viscosity)
        self.zeta_law = law("bulk_viscosity", bulk_viscosity)
        self.kappa_law = law("conductivity", conductivity)

    def __repr__(self):
        return (f"Transport(viscosity={self.eta_law!r}, bulk_viscosity={self.zeta_law!r}, "
                f"conductivity={self.kappa_law!r})")

    @property
    def viscosity(self) -> float:
        """η at the reference state."""
        return self.eta_law.value

    @property
    def bulk_viscosity(self) -> float:
        return self.zeta_law.value

    @property
    def conductivity(self) -> float:
        return self.kappa_law.value

    @property
    def viscous(self) -> bool:
        """η or ζ nonzero: the stress terms of Eqs. 11-12 are there."""
        return self.viscosity != 0.0 or self.bulk_viscosity != 0.0

    @property
    def conducting(self) -> bool:
        """κ nonzero: the heat current of Eq. 12 is there."""
        return self.conductivity != 0.0

    @property
    def constant(self) -> bool:
        """η, ζ, κ all independent of the state."""
        return all(law.constant for law in (self.eta_law, self.zeta_law, self.kappa_law))

    def isothermal(self, T):
        """η and ζ held at the fixed temperature ``T`` (:meth:`PowerLaw.at_temperature`) and no
        κ: the transport of a model without an energy equation, which has no heat current."""
        return Transport(self.eta_law.at_temperature(T), self.zeta_law.at_temperature(T), 0.0)

    def eta(self, rho, T):
        return self.eta_law(rho, T)

    def zeta(self, rho, T):
        return self.zeta_law(rho, T)

    def kappa(self, rho, T):
        return self.kappa_law(rho, T)
