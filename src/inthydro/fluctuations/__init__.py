"""Thermal fluctuations (paper Sec. II D, Eqs. 20-25, 42-44; docs/theory/fluctuations.md): the
Landau-Lifshitz random fluxes, the stochastic integrators and the structure factors."""
