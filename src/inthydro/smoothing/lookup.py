"""The kernel by name, or from a user's radial profile: the lookup above every kernel class
(:mod:`.library` registers the named ones, :mod:`.profile` makes a profile's), so that
:mod:`.base` needs neither."""
from __future__ import annotations

from .._checks import did_you_mean
from . import library  # noqa: F401  (registers the named kernels)
from .base import kernel_class, kernel_names
from .profile import ProfileKernel


def kernel(name, r0, **options):
    """The kernel called ``name`` with width ``r0``.

    ``name`` may instead be a callable ``φ(q)``, a user-supplied radial profile of ``q = r/r0``,
    normalized numerically (see :class:`~inthydro.smoothing.profile.ProfileKernel`).
    """
    if callable(name):
        return ProfileKernel(name, r0, **options)
    cls = kernel_class(name)
    if cls is None:
        known = kernel_names()
        raise ValueError(f"name={name!r}: unknown kernel{did_you_mean(name, known)}; "
                         f"known: {', '.join(known)}")
    return cls(r0, **options)
