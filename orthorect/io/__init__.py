"""Input and output helpers: rasters (atomic writes), safe XML."""
