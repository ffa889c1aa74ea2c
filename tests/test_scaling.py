"""The scaling model of docs/performance.md (Scaling) (inthydro.scaling) against its terms worked by hand, the
batch sizes it is given against the models' own, and the decompositions' limits.  Nothing is
timed."""
import math

import pytest

from inthydro import scaling
from inthydro.cases import build, load
from inthydro.fft import MPIFFTTransforms

from test_cases import CASES


def test_the_stated_cluster_and_the_transforms_chunk_rule():
    m = scaling.HDR_CLUSTER
    assert (m.fft_rate, m.alpha, m.beta) == (1.5e9, 1.5e-6, 25e9 / 128)
    assert scaling.MIN_MESSAGE_BYTES == MPIFFTTransforms.MIN_MESSAGE_BYTES == 65536
    assert scaling.chunk(41, 65536) == 1 and scaling.chunk(41, 65535) == 2
    assert scaling.chunk(41, 1) == 41 and scaling.chunk(5, 8192) == 5


def test_process_grids_and_where_each_decomposition_stops():
    assert scaling.process_grid(4096, "pencil") == (64, 64)
    assert scaling.process_grid(8, "pencil") == (2, 4)
    assert scaling.process_grid(512, "slab") == (512,)
    assert scaling.fits((512,) * 3, 512, "slab") and not scaling.fits((512,) * 3, 513, "slab")
    # a pencil cuts the half spectrum's N//2 + 1 planes too: 2048 ranks of 512³ (32 x 64) fit,
    # 4096 of 64³ (64 x 64) do not (33 planes along z)
    assert scaling.fits((512,) * 3, 2048, "pencil") and not scaling.fits((64,) * 3, 4096, "pencil")
    with pytest.raises(ValueError, match="^decomposition='cube': must be slab or pencil$"):
        scaling.process_grid(8, "cube")


def test_a_step_by_hand():
    """1024³ on 512 ranks, slab, batches (9, 32) (an earlier integral model's): 164 transforms of
    2.5 N log2 N flops over 512 ranks; each field's 8N/512 bytes sent 511/512 to the other ranks,
    at beta; 64 kB chunks of 32 kB messages: 2 fields an all-to-all, 4 (5 + 16) a step."""
    m = scaling.Machine("test", fft_rate=1e9, alpha=2e-6, beta=1e8)
    N, P = 1024**3, 512
    t = scaling.step_time((1024,) * 3, P, "slab", (9, 32), 1e-6, m)
    assert t["fft"] == pytest.approx(164 * 2.5 * N * 30 / P / 1e9, rel=1e-12)
    assert t["bandwidth"] == pytest.approx(164 * 8 * N / P * (511 / 512) / 1e8, rel=1e-12)
    assert t["exchanges"] == 4 * (5 + 16)
    assert t["latency"] == pytest.approx(84 * 2e-6 * 511, rel=1e-12)
    assert t["pointwise"] == pytest.approx(1e-6 * N / P, rel=1e-12)
    assert t["total"] == pytest.approx(sum(t[k] for k in ("fft", "bandwidth", "latency",
                                                          "pointwise")), rel=1e-12)
    # a pencil of the same ranks (16 x 32) transposes twice, among 16 and among 32
    p = scaling.step_time((1024,) * 3, P, "pencil", (9, 32), 1e-6, m)
    assert p["bandwidth"] == pytest.approx(164 * 8 * N / P * (15 / 16 + 31 / 32) / 1e8,
                                           rel=1e-12)
    # messages of 1 MB and 512 kB: one field an all-to-all, 4 x 41 a step per transpose
    assert p["fft"] == t["fft"] and p["exchanges"] == 2 * 4 * 41


def _docs_batches():
    """The batches docs/performance.md's scaling model takes as input (its ``batches = {…}`` line)."""
    import ast
    import re
    text = (CASES.parent / "docs" / "performance.md").read_text()
    return ast.literal_eval(re.search(r"^>>> batches = (\{.*\})$", text, re.M)[1])


@pytest.mark.parametrize("model,batches", sorted(_docs_batches().items()))
def test_the_batches_docs_scaling_states_are_the_models(model, batches):
    """The 3D Taylor–Green case's batched transforms per tendency (docs/performance.md's scaling input)."""
    run = build(load(CASES / "taylor_green_3d.toml", ["grid.shape=[8, 8, 8]",
                                                      f"model.equations='{model}'"])[0])
    m = run.model
    found = (m._fwd.size, m._inv.size) if model == "integral" else \
        (m._first.size, m._fluxes.size, m._deriv.size, m.state.size)
    assert found == batches
    count = m.fft_count()
    assert count["forward"] + count["inverse"] == sum(batches)
    assert math.prod(run.grid.shape) == 512
