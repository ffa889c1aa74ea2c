"""How pysph_2d_00010.hdf5 and pysph_2d_00010.npz were made: by PySPH's own writer.

Run with PySPH 1.0b2 installed (``pip install cython mako cyarray compyle`` then
``pip install --no-build-isolation pysph==1.0b2``), from this folder:
``python make_pysph_fixtures.py``.  ``pysph.solver.utils.dump`` is the call a PySPH solver makes
for every output (``Solver.dump_output``), with the solver data it passes (``dt``, ``t``,
``count``); the file name is the solver's ``<fname>_<count:05d>``.  Two particle arrays, as a
PySPH case has them: a 4x4 ``fluid`` (a shear wave u = 0.1 sin 2πy, a density and pressure wave
in x) and a two-particle ``solid``; 2D, so PySPH stores z = w = 0.
"""
import numpy as np
from pysph.base.utils import get_particle_array
from pysph.solver.utils import dump

x, y = np.mgrid[0.125:1:0.25, 0.125:1:0.25]
x, y = x.ravel(), y.ravel()
fluid = get_particle_array(name="fluid", x=x, y=y, u=0.1 * np.sin(2 * np.pi * y),
                           rho=1 + 0.01 * np.cos(2 * np.pi * x), m=np.full_like(x, 0.0625),
                           h=np.full_like(x, 0.3), p=0.1 * np.cos(2 * np.pi * x))
fluid.add_output_arrays(["p"])
solid = get_particle_array(name="solid", x=np.array([0.0, 1.0]), y=np.array([-0.1, -0.1]),
                           m=np.ones(2), h=np.full(2, 0.3), rho=np.ones(2))
solver_data = {"dt": 1e-3, "t": 0.01, "count": 10}
for ext in ("hdf5", "npz"):
    dump(f"pysph_2d_00010.{ext}", [fluid, solid], solver_data)
