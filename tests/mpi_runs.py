"""Runs of tests/test_mpi.py under ``mpirun``: ``python mpi_runs.py JOBS.json`` runs each job
``{"case", "set", "out", "restart"}`` with :func:`inthydro.driver.run_case` in this one process
per rank (one launch for every run: MPI's start-up is the slow part), ``$INTHYDRO_DECOMPOSITION``
set to the job's ``decomposition`` when it names one."""
import json
import os
import sys

os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
os.environ.setdefault("INTHYDRO_FFTW_EFFORT", "FFTW_ESTIMATE")

from inthydro.driver import run_case  # noqa: E402

for job in json.load(open(sys.argv[1])):
    os.environ["INTHYDRO_DECOMPOSITION"] = job.get("decomposition", "slab")
    run_case(job["case"], job.get("set", []), job["out"], restart=job.get("restart"))
