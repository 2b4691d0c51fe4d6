"""trubal: a re-creation of Cundall's TRUBAL 1.51 discrete element program for spheres in a
periodic cell, with a Reynolds-equation pore-fluid lubrication plugin."""

__version__ = "0.1.0"
