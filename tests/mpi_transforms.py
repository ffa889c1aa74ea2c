"""Transforms and tendencies of tests/test_mpi.py under ``mpirun``: ``python mpi_transforms.py
OUT.npz DECOMPOSITION...`` builds, for each decomposition, the distributed transforms of a 3D and
a 2D grid and both models on a small 3D Taylor–Green case, and writes from rank 0: each batch
transformed (gathered), each model's tendency (gathered), the all-to-alls of one RK4 step and of
its transforms one field at a time, and the layout's transposes and chunk."""
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("INTHYDRO_FFTW_EFFORT", "FFTW_ESTIMATE")
os.environ.setdefault("INTHYDRO_THREADS", "1")

import numpy as np  # noqa: E402

from inthydro.cases import build, load  # noqa: E402
from inthydro.fft import make_transforms  # noqa: E402
from inthydro.parallel import MPILayout  # noqa: E402

CASES = Path(__file__).resolve().parent.parent / "cases"
#: (model, grid) of the tendencies compared with the serial ones
MODELS = (("integral", [8, 6, 10]), ("navier-stokes", [8, 10, 6]))

out, results = {}, {}
for dec in sys.argv[2:]:
    for shape in ((8, 6, 10), (10, 12)) if "x" not in dec else ((8, 6, 10),):
        layout = MPILayout(shape, decomposition=dec, effort="FFTW_ESTIMATE")
        T = make_transforms(shape, layout=layout)
        a = np.random.default_rng(len(shape)).standard_normal((2, 3) + shape)
        f = T.forward(layout.local(a))
        src, dst = T.workspace("inverse", (2, 3))     # the plans' own arrays, no copies
        src[...] = f
        back = T.inverse(src, out=dst)
        g = np.empty((2, 3) + layout.spectral_shape, dtype=complex)
        pieces = layout.comm.gather((layout.local_spectral_slice, f), root=0)
        backs = layout.gather(back)
        if layout.is_root:
            for sl, piece in pieces:
                g[(Ellipsis,) + sl] = piece
            key = f"{dec}_{len(shape)}d"
            out[f"{key}_input"], out[f"{key}_forward"], out[f"{key}_back"] = a, g, backs
            results[key] = {"exchanges": T.exchanges, "transposes": T.transposes,
                            "chunk": T.chunk(6), "spectral": [[s.start, s.stop] for s in
                                                             layout.local_spectral_slice]}
    os.environ["INTHYDRO_DECOMPOSITION"] = dec
    for model, shape in MODELS:
        case, _ = load(CASES / "taylor_green_3d.toml",
                       [f"grid.shape={shape}", f"model.equations='{model}'", "kernel.r0=0.6"])
        run = build(case)
        T = run.model.transforms
        rhs = run.grid.layout.gather(run.model.rhs(run.state))
        step = run.simulation._stepper(1e-3)
        step(run.state)
        T.reset_counts()
        step(run.state)
        per_step, fields = T.exchanges, T.counts["forward"] + T.counts["inverse"]
        if run.grid.layout.is_root:
            key = f"{dec}_{model}"
            out[f"{key}_rhs"] = rhs
            results[key] = {"exchanges": per_step, "field_transforms": fields,
                            "transposes": T.transposes, "ranks": run.grid.layout.size,
                            "fused": bool(run.model.fused)}
if out:
    np.savez(sys.argv[1], **out)
    Path(sys.argv[1]).with_suffix(".json").write_text(json.dumps(results))
