"""The raw image, read by windows in a reader thread of its own."""

from __future__ import annotations

import concurrent.futures as cf

import numpy as np
import rasterio
from rasterio.windows import Window


class Source:
    """The raw image, read (all bands, by windows) in one reader thread of its own that lives as
    long as the scene: the dataset is opened, read and closed in that thread, never torn down
    while another thread writes the output (GDAL's shared block cache)."""

    def __init__(self, path: str, with_mask: bool = False):
        """``with_mask``: each window comes with the image's own mask band as one more band
        after the image's (0 where a pixel is not valid; :attr:`BandLayout.src_alpha` then
        indexes it)."""
        self.path = path
        self.with_mask = with_mask
        self._ds = None
        self._pool: cf.ThreadPoolExecutor | None = None

    def _read(self, row0: int, col0: int, rows: int, cols: int) -> np.ndarray:
        if self._ds is None:
            self._ds = rasterio.open(self.path)
        win = Window(col0, row0, cols, rows)
        data = self._ds.read(window=win)
        if not self.with_mask:
            return data
        mask = self._ds.read_masks(1, window=win)
        return np.concatenate([data, mask[None].astype(data.dtype)])

    def _close(self) -> None:
        if self._ds is not None:
            self._ds.close()
            self._ds = None

    def submit(self, row0: int, col0: int, rows: int, cols: int) -> cf.Future:
        """Read a window in the reader thread (a future of the array)."""
        if self._pool is None:
            self._pool = cf.ThreadPoolExecutor(1, thread_name_prefix="orthorect-read")
        return self._pool.submit(self._read, row0, col0, rows, cols)

    def close(self) -> None:
        """Close the dataset in its thread, then end the thread."""
        if self._pool is not None:
            self._pool.submit(self._close).result()
            self._pool.shutdown(wait=True)
            self._pool = None
