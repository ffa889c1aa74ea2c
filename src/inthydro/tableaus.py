"""The Runge–Kutta tableaus of the integrators, as numbers: the data that the steppers of
:mod:`inthydro.integrators` are built from and that :mod:`inthydro.fluctuations.modes`
propagates to predict the stochastic steppers' Δt bias.

Pure data and one rule of combination (:func:`weighted_noise`), importing nothing of the
package: both the integrators and the analyses of them stand on it, so it sits at the bottom
of the layers (docs/architecture.md), below the noise (:mod:`inthydro.fluctuations.noise`,
which forms a stage's noise with :func:`weighted_noise`) and the linearization.
"""
from __future__ import annotations

import math

#: Classical RK4 (Kutta 1901; Hairer, Nørsett & Wanner, *Solving ODEs I*, Table 1.2) as a
#: Butcher tableau ``(A, b, c)``; :func:`inthydro.integrators.explicit.classic_rk4` is these
#: stages written out (tests/test_stepping.py holds the two to each other)
RK4 = (((0.0, 0.0, 0.0, 0.0),
        (0.5, 0.0, 0.0, 0.0),
        (0.0, 0.5, 0.0, 0.0),
        (0.0, 0.0, 1.0, 0.0)),
       (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0),
       (0.0, 0.5, 0.5, 1.0))

#: SSP-RK(4,3), the four-stage third-order strong-stability-preserving method of Spiteri & Ruuth
#: (SIAM J. Numer. Anal. 40, 469, 2002; Kraaijevanger 1991), SSP coefficient 2, as a Butcher
#: tableau ``(A, b, c)``; it is stable along the imaginary axis to |λΔt| = 2.156 and along the
#: negative real axis to 5.149 (its stability polynomial 1 + z + z²/2 + z³/6 + z⁴/48)
SSP_RK43 = (((0.0, 0.0, 0.0, 0.0),
             (0.5, 0.0, 0.0, 0.0),
             (0.5, 0.5, 0.0, 0.0),
             (1.0 / 6.0, 1.0 / 6.0, 1.0 / 6.0, 0.0)),
            (1.0 / 6.0, 1.0 / 6.0, 1.0 / 6.0, 0.5),
            (0.0, 0.5, 1.0, 0.5))

#: SSP-RK3 (Shu & Osher, J. Comput. Phys. 77, 439, 1988, Eq. 2.18) in Shu–Osher form: stage i is
#: ``y_i = a_i y + c_i (y_{i−1} + Δt f(y_{i−1}))`` from ``y_0 = y``, ``(a_i, c_i)`` per stage
SSP_RK3 = ((0.0, 1.0), (0.75, 0.25), (1.0 / 3.0, 2.0 / 3.0))

#: the weights of the second noise sample in the three stages (Donev et al. 2010, Sec. 3.2)
RK3_BETAS = ((2.0 * math.sqrt(2.0) + math.sqrt(3.0)) / 5.0,
             (-4.0 * math.sqrt(2.0) + 3.0 * math.sqrt(3.0)) / 5.0,
             (math.sqrt(2.0) - 2.0 * math.sqrt(3.0)) / 10.0)

#: The stochastic steppers as tableaus (:func:`inthydro.integrators.stochastic.stochastic_stages`):
#: ``(a_i, c_i, w_i)`` per stage.  :mod:`inthydro.fluctuations.modes` propagates the same data
#: to predict their Δt bias.
STOCHASTIC_STAGES = {
    "euler-maruyama": ((0.0, 1.0, (1.0,)),),
    "rk3-stochastic": ((0.0, 1.0, (1.0, RK3_BETAS[0])),
                       (0.75, 0.25, (1.0, RK3_BETAS[1])),
                       (1.0 / 3.0, 2.0 / 3.0, (1.0, RK3_BETAS[2]))),
}


def weighted_noise(samples, weights):
    """``Σ_i w_i z_i``, the noise of a stochastic stage from the step's samples (a weight of 1
    on the first takes it as it is)."""
    noise = samples[0] if weights[0] == 1.0 else weights[0] * samples[0]
    for w, sample in zip(weights[1:], samples[1:]):
        noise = noise + w * sample
    return noise
