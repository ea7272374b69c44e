"""granulence-harness: validation harness for 2D DEM codes against YADE and Radjai & Roux (2002)."""

__version__ = "0.1.0"
