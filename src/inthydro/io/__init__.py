"""Output: the CF netCDF4 frame writer and the restart reader."""
from .netcdf import FrameWriter, read_restart

__all__ = ["FrameWriter", "read_restart"]
