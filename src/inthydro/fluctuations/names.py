"""The names the fluctuations' commands take, alone in a module that imports nothing, so that
the command line can offer them without importing the structure factors (xarray: its start-up,
benchmarks/startup.py)."""

#: how :func:`~.structure.static_structure` estimates the shells' errors (its ``errors``):
#: ``auto``, ``markov`` (each mode's Markov chain), ``window`` (Sokal's window)
ERROR_METHODS = ("auto", "markov", "window")

#: the generators of unit normals a case's ``fluctuations.generator`` names
#: (:data:`~.stream.NORMALS`, in this order): ``philox`` (counter-based, the default) and
#: ``pcg64`` (the chunked PCG64 streams of runs before it)
GENERATORS = ("philox", "pcg64")
