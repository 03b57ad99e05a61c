"""The 2D and 3D kernel modules written by :mod:`gsph.codegen`."""
