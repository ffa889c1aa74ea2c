"""The particle connection (paper Sec. III; docs/theory.md §11): particle snapshots read and
written as the particle codes write them, the continuum fields sampled where the particles are,
particle initial conditions from a case, and the comparison of a snapshot with a run.

    read_snapshot(path, format=None, ...)   a snapshot as an xarray Dataset on ``particle``
    write_snapshot(ds, path, format)        the same in pysph, pysph-npz, lammps, sphinxsys, csv, npz
    sample(run, points, time=None, ...)     a run's fields at points (exact Fourier series)
    particle_state(run, spacing, ...)       particles of a case's initial state
    compare(run, snapshot, time=None, ...)  a snapshot's errors at its particles
"""
from .compare import compare
from .formats import FORMATS, read_snapshot, write_snapshot
from .initial import particle_state
from .sample import sample

__all__ = ["FORMATS", "compare", "particle_state", "read_snapshot", "sample", "write_snapshot"]
