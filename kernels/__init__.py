"""Taichi kernels of delaymap (shipped as ``delaymap.kernels``)."""
