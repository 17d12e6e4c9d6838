"""ancm-fenicsx: droplet impact on elastic substrates - ANCM on FEniCSx and an SPH benchmark.

Sign convention (stated once, used everywhere): the z axis points into the substrate (the
paper's impact direction), the impact face is z = 0, and a positive vertical displacement u_z is
a depression of the surface. All quantities are in SI units.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
