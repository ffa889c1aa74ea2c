"""inthydro: the integral hydrodynamics of Romero-Rochín and Rubí (Phys. Rev. E 58, 1843, 1998)
on periodic grids.

Public API::

    Grid(shape, length)                   a periodic grid
    kernel(name, r0)                      a radial kernel: f, W, fhat, moments (Eqs. 1-6, 30-32)
    kernels()                             the kernel names
    Interpolant(grid, kernel, quadrature) I[A] = grad(f * A): grad, div, div_tensor (Eq. 1)
    sample(run, points, time=None)        a run's fields at arbitrary points
                                          (docs/theory/particles.md#particle-codes)

and, by module: ``fluid`` (separable equations of state, transport laws), ``models.integral``
(Eqs. 10-12), ``models.navier_stokes`` (the reference, Eqs. 7-9), ``models.linear`` (exact
linear modes: the one per-mode linearization), ``integrators`` (the registered schemes and the
one ``Equation`` they step), ``simulation`` (marching), ``cases`` (case files), ``io``
(netCDF, plots), ``study`` (convergence sweeps), ``particles`` (snapshots of particle codes: read, write, start,
compare), ``fluctuations`` (random fluxes, exact update, structure factors and their
predictions); the command line is
``inthydro run | plot | converge | kernels | sample | compare | particles | structure``.
"""
from ._version import __version__
from .grid import Grid
from .smoothing import Kernel, kernel, kernel_names as kernels
from .interpolant import Interpolant
from .fft import backends, make_transforms

__all__ = ["Grid", "Kernel", "kernel", "kernels", "Interpolant", "backends", "make_transforms",
           "sample", "__version__"]


def __getattr__(name):
    """``inthydro.sample``, imported when first asked for (it brings xarray and finufft)."""
    if name == "sample":
        from .particles.sampling import sample
        return sample
    raise AttributeError(f"module 'inthydro' has no attribute {name!r}")
