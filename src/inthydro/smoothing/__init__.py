"""Radial smoothing kernels ``f``, ``W = -f'``, their moments and Fourier transforms (Eqs. 1–6,
30–32), and (``conventions``) the particle codes' kernels and smoothing lengths mapped to ours.
Importing this package registers the library's kernels."""
from .base import Kernel, kernel_names, register_kernel, sphere_measure  # noqa: F401
from . import library  # noqa: F401  (registers the kernels)
from .lookup import kernel  # noqa: F401
from .profile import ProfileKernel  # noqa: F401
from . import conventions  # noqa: F401  (the particle codes' kernels: h -> r0)
