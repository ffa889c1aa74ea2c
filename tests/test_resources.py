"""The memory estimate that refuses a grid too large for the machine, against the resident peak
of real runs (measured in a fresh process: building, stepping, diagnostics, output fields)."""
import json
import subprocess
import sys

import pytest

from inthydro.cases import resolve
from inthydro.cases.resources import FUSED_BYTES, bytes_per_point, frame_count
from inthydro.fluid import IdealGas, Isothermal, Tait, Transport, VanDerWaals
from inthydro.models.integral import BatchLayout
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.simulation import output_times

# the peak of this process's own memory: VmHWM belongs to the address space exec made, whereas
# getrusage's ru_maxrss carries over the parent's peak (Linux keeps it across fork and exec)
PEAK = """
import json, sys
from inthydro.cases import build, resolve
from inthydro.diagnostics import diagnostics

def peak():
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmHWM:"))

case = resolve(json.loads(sys.argv[1]))
base = peak()
run = build(case)
y, _ = run.simulation.advance(run.state, 0.0, 3 * case["time"]["dt"])
diagnostics(run.model, y)
run.model.fields(y)
from inthydro.models import fused
print(peak() - base, int(fused.AVAILABLE))
"""

CONFIGS = {
    "integral 2D lattice vdW dealiased": (
        {"grid": {"shape": [384, 384]}, "kernel": {"name": "gaussian", "r0": 0.3, "quadrature": "lattice"},
         "model": {"dealias": True}, "fluid": {"eos": "van-der-waals", "a": 0.1, "b": 0.1,
                                               "viscosity": 0.01, "conductivity": 0.01,
                                               "temperature_exponent": 0.7}},
        lambda: BatchLayout(2, VanDerWaals(1.0, 5 / 3, 0.1, 0.1), Transport(0.01, 0, 0.01, 0.7)).fields(True)),
    "integral 3D": (
        {"grid": {"shape": [48, 48, 48]}, "kernel": {"name": "gaussian", "r0": 0.3},
         "fluid": {"viscosity": 0.01, "conductivity": 0.01, "temperature_exponent": 0.7}},
        lambda: BatchLayout(3, IdealGas(), Transport(0.01, 0, 0.01, 0.7)).fields()),
    "integral 2D isothermal tait, rho-dependent eta": (
        {"grid": {"shape": [384, 384]}, "kernel": {"name": "gaussian", "r0": 0.3},
         "model": {"energy": False},
         "fluid": {"eos": "tait", "sound_speed": 3.0, "viscosity": 0.01, "density_exponent": 1.0}},
        lambda: BatchLayout(2, Isothermal(Tait(1.0, 3.0), 1.0),
                            Transport(0.01, density_exponent=1.0), energy=False).fields(),
        3),
    "navier-stokes 3D": (
        {"grid": {"shape": [48, 48, 48]}, "model": {"equations": "navier-stokes"},
         "fluid": {"viscosity": 0.01, "conductivity": 0.01}},
        lambda: NavierStokesModel.batch_fields(3, Transport(0.01, 0, 0.01))),
}


@pytest.mark.parametrize("name", CONFIGS)
def test_the_estimate_bounds_the_measured_peak(name):
    raw, fields, *state = CONFIGS[name]
    raw = dict(raw, initial={"type": "taylor_green", "amplitude": 0.3}, time={"t_end": 1.0, "dt": 1e-4})
    case = resolve(raw)
    shape = case["grid"]["shape"]
    points = 1
    for n in shape:
        points *= n
    run = subprocess.run([sys.executable, "-c", PEAK, json.dumps(raw)], capture_output=True,
                         text=True, check=True)
    measured, fused = map(int, run.stdout.split())
    # per point, and numba's compiled code once where it is installed: the fused kernels of a
    # model that runs them, and classic_rk4's one-pass y + c k (fused.axpy) in every run
    estimate = points * bytes_per_point(len(shape), fields(), *state) + fused * FUSED_BYTES
    assert measured <= estimate <= 1.4 * measured, (measured / points, estimate / points)


@pytest.mark.parametrize("t_end,every", [(1.0, 0.25), (1.0, 0.3), (0.9, 0.3), (2.0, 5.0), (1.0, 1 / 3)])
def test_the_frame_count_is_that_of_the_output_times(t_end, every):
    assert frame_count(t_end, every) == len(output_times(t_end, every))


class _Ranks:
    """The layout of ``ranks`` ranks splitting ``shape``'s first axis, ``per_node`` to a node,
    seen from rank 0 (collectives the identity: every rank's block is rank 0's, the largest)."""
    distributed, is_root, pfft = True, True, None

    def __init__(self, shape, ranks, per_node):
        self.local_shape = (-(-shape[0] // ranks),) + tuple(shape[1:])
        self._per_node = per_node

    def max(self, x):
        return x

    min = max

    def node_ranks(self):
        return self._per_node


def test_a_run_that_fits_across_ranks_is_not_refused(monkeypatch):
    """8192² (about 55 GB serially) on a machine of 24 GB: refused on one rank, and on 4 ranks
    that share one node; accepted on 4 ranks on 4 nodes, each rank then needing a quarter of
    the points' memory plus rank 0's gathered frame (7 fields) and one field more, and numba's
    (each rank runs the fused kernels on its block)."""
    from inthydro.cases import resources
    monkeypatch.setattr(resources, "available_memory", lambda: 24 * 10**9)
    case = resolve({"grid": {"shape": [8192, 8192]}, "kernel": {"r0": 0.01},
                    "initial": {"type": "taylor_green", "amplitude": 0.3},
                    "time": {"t_end": 1.0, "dt": 1e-4}})
    with pytest.raises(ValueError, match=r"^grid.shape=\[8192, 8192\]: the run needs about "):
        resources.check_memory(case, 25)
    with pytest.raises(ValueError, match=r"per rank \(.* GB for the 4 ranks on a node\), "
                                         r"24 GB available$"):
        resources.check_memory(case, 25, layout=_Ranks((8192, 8192), 4, 4))
    serial = 8192**2 * bytes_per_point(2, 25)
    need = resources.check_memory(case, 25, layout=_Ranks((8192, 8192), 4, 1))
    from inthydro.models.fused import AVAILABLE
    assert need == serial / 4 + 8 * 8192**2 * (6 + 1) + (FUSED_BYTES if AVAILABLE else 0)
