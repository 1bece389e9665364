"""The OpenCL engine: device and programs, tile planning, the ortho driver, numpy twins."""
