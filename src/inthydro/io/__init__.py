"""Output: the netCDF4 frame writer."""
from .netcdf import FrameWriter

__all__ = ["FrameWriter"]
