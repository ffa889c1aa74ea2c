"""The names a study takes, alone in a module that imports nothing, so that the command line
can offer them without importing the study (its start-up: benchmarks/startup.py)."""

#: ``navier-stokes`` (the reference model on the same grid), ``analytic`` (the exact linear
#: mode of a wave case), ``finest`` (the smallest-r0, largest-n run, resampled)
REFERENCES = ("navier-stokes", "analytic", "finest")
