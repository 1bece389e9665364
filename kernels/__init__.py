"""OpenCL sources of orthorect, shipped as package data (``orthorect.kernels``)."""
