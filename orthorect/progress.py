"""The one progress bar of the command line (tqdm): ``label: stage [####....] done/total unit
[elapsed<ETA, rate] tail``, for ``ortho`` (planning, tiles, writing or overviews), ``batch``
(jobs, and the running job's tiles), ``simulate`` and ``rpc-fit`` (their stages).

Thread-safe (the writers of split scenes and Dask's event handler report from threads);
redrawn at most every 0.1 s and when forced; nothing is drawn when ``enabled`` is false (not a
terminal, ``--quiet``). tqdm loads when the first bar is drawn, not at start-up.
"""

from __future__ import annotations

import sys
import threading


class ProgressBar:
    """A progress bar whose counts are set absolutely (``update(done, total)``), as the
    engine's tile callback and the batch runner report them."""

    def __init__(self, label: str, unit: str, total: int = 0, enabled: bool = True,
                 stream=None):
        self.label, self.unit, self.total = label, unit, total
        self.enabled = enabled
        self.stream = stream
        self.done = 0
        self.extra = ""
        self.tail = ""
        self.stage_name = ""
        self._bar = None
        self._lock = threading.Lock()

    def _tqdm(self):
        if self._bar is None:
            import shutil

            from tqdm import tqdm

            # a pseudo-terminal without a size (0 x 0) would hide tqdm's bar
            size = shutil.get_terminal_size((100, 24))
            # position 0: one line of its own, whatever other tqdm bar the process holds (tqdm
            # would nest it under a live one and move the cursor up at the close)
            self._bar = tqdm(total=self.total or None, unit=self.unit, leave=False, position=0,
                             file=self.stream or sys.stderr, mininterval=0.1,
                             ncols=size.columns or 100, nrows=size.lines or 24,
                             desc=self._desc(),
                             bar_format="{desc} {bar:24} {n_fmt}/{total_fmt} " + self.unit
                                        + " [{elapsed}<{remaining}, {rate_fmt}]{postfix}")
        return self._bar

    def _desc(self) -> str:
        return f"{self.label}: {self.stage_name}" if self.stage_name else self.label

    def stage(self, name: str, total: int | None = None, unit: str | None = None) -> None:
        """A new stage (``planning``, ``tiles``, ``overviews`` ...): the counts restart when
        ``total`` is given; drawn at once."""
        with self._lock:
            self.stage_name = name
            if not self.enabled:
                return
            bar = self._tqdm()
            bar.set_description_str(self._desc(), refresh=False)
            if unit is not None:
                self.unit = unit
                bar.unit = unit
            if total is not None:
                self.total, self.done = total, 0
                bar.reset(total=total or None)
            bar.refresh()

    def update(self, done: int, total: int | None = None, tail: str | None = None,
               extra: str | None = None, force: bool = False) -> None:
        """``done`` of ``total`` (unchanged when None); ``extra`` follows the counts (``, 1
        failed``), ``tail`` names what runs now (a job's tiles)."""
        with self._lock:
            self.done = done
            self.total = self.total if total is None else total
            self.tail = self.tail if tail is None else tail
            self.extra = self.extra if extra is None else extra
            if not self.enabled:
                return
            bar = self._tqdm()
            if total is not None and bar.total != (total or None):
                bar.total = total or None
            post = (self.extra + self.tail).strip(" ,")
            bar.set_postfix_str(post, refresh=False)
            bar.update(done - bar.n)
            if force or done == self.total:
                bar.refresh()

    def close(self) -> None:
        with self._lock:
            if self._bar is not None:
                self._bar.close()
                self._bar = None
