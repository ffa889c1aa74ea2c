"""The particle connection (paper Sec. III; docs/theory/particles.md#particle-codes): particle
snapshots read and written as the particle codes write them, the continuum fields sampled where the
particles are, particle initial conditions from a case, and the comparison of a snapshot with a run.

    read_snapshot(path, format=None, ...)   a snapshot as an xarray Dataset on ``particle``
    write_snapshot(ds, path, format)        the same in pysph, pysph-npz, lammps, sphinxsys, csv, npz
    sample(run, points, time=None, ...)     a run's fields at points (exact Fourier series)
    particle_state(run, spacing, ...)       particles of a case's initial state
    compare(run, snapshot, time=None, ...)  a snapshot's errors at its particles
"""
#: each name of the API, by the module that defines it: imported when first asked for, so that
#: the command line, which registers the particle commands, starts without xarray and h5py
_API = {"compare": "compare", "FORMATS": "formats", "read_snapshot": "formats",
        "write_snapshot": "formats", "particle_state": "initial", "sample": "sampling"}

__all__ = sorted(_API)


def __getattr__(name):
    if name not in _API:
        raise AttributeError(f"module 'inthydro.particles' has no attribute {name!r}")
    from importlib import import_module
    return getattr(import_module(f".{_API[name]}", __name__), name)
