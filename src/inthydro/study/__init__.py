"""Convergence studies: sweeps in r0, grid size, kernel and quadrature, errors against a reference,
fitted orders — an xarray Dataset with dimensions ``(kernel, quadrature, r0, n)``.

References (:mod:`.references`)
    ``navier-stokes``  the reference model (Eqs. 7–9) on the same grid: the limit r0 → 0 (Eq. 6);
    ``analytic``       the exact linear Navier–Stokes–Fourier mode (docs/theory/laws.md#linear-modes
    with
                       ``k_eff = k``) of a ``sound_wave`` or ``shear_wave`` case, ideal gas;
    ``finest``         the run with the smallest r0 and the largest n of the same kernel and
                       quadrature, resampled spectrally onto each grid (its own entry is NaN).

Errors are absolute: ``L2 = sqrt(mean((a - b)²))`` and ``L∞ = max |a - b|`` of each field
(``rho, vx…, T, p, e``) at ``t_end``.  Orders (:mod:`.fit`) are least-squares slopes of
``log(error)`` against ``log(r0)`` (``order_r0_*``, for each n) and against ``-log(n)``
(``order_n_*``, for each r0), each with its standard error (``*_stderr``: NaN for a fit of two
points, which leaves no residual; :func:`~.fit.summary` prints such an order without ±).

The modules, one job each: :mod:`.sweep` (the study), :mod:`.runs` (the process pool and the
cache of finished runs), :mod:`.references`, :mod:`.fit`, :mod:`.plot`, :mod:`.names` (the
names a study takes).  Each name below is imported from its module when first asked for, so that
importing the package (as the command line does for :data:`~.names.REFERENCES`) costs nothing.
"""
from importlib import import_module

#: each public name and the module that defines it
_WHERE = {"converge": "sweep", "is_study": "sweep", "fit_order": "fit", "plot_study": "plot",
          "REFERENCES": "names", "analytic_state": "references", "resample": "references",
          "run_final_state": "runs"}

__all__ = list(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        return getattr(import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
