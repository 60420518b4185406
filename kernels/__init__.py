"""Warp kernels and functions of warpgrid: no Python state, no I/O.

Installed as ``warpgrid.kernels``; each file is one Warp module.
"""
