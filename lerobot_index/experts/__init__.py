"""Scripted GR-1 + dexterous-hand experts that write robosuite demo.hdf5 files (the embedded default data)."""
