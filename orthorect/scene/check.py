"""Validation of the parsed JSON of a scene model: every check names the file, the key path (with
the index) and the offending value, in one :class:`~orthorect.errors.SceneError`."""

from __future__ import annotations

import json
import math
import re
import stat
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SceneError
from .limits import MAX_ARRAY_VALUES
from .motion import Interpolation

__all__ = ["Checker", "show"]


def show(value: Any) -> str:
    """A short JSON-like text of ``value`` for an error message (at most 60 characters)."""
    if isinstance(value, np.generic):
        value = value.item()
    text = json.dumps(value, default=repr) if not isinstance(value, np.ndarray) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class Checker:
    """Checks of JSON values; ``source`` names the file, ``base`` is where ``@f.npy`` arrays
    are (None: the working directory)."""

    def __init__(self, source: str, base: Path | None):
        self.source = source
        self.base = base

    def fail(self, path: str, message: str) -> SceneError:
        return SceneError(f"{self.source}: {path}: {message}")

    def obj(self, value: Any, path: str) -> dict:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected an object, got {show(value)}")
        return value

    def need(self, obj: dict, key: str, path: str) -> Any:
        if key not in obj:
            raise self.fail(f"{path}.{key}" if path else key, "missing")
        return obj[key]

    def unknown(self, obj: dict, allowed: set[str], path: str) -> None:
        for key in obj:
            if key not in allowed:
                where = f"{path}.{key}" if path else key
                raise self.fail(where, f"unknown key (allowed: {', '.join(sorted(allowed))})")

    def number(self, value: Any, path: str, *, positive: bool = False) -> float:
        if isinstance(value, bool | np.bool_) or not isinstance(
            value, int | float | np.integer | np.floating
        ):
            raise self.fail(path, f"expected a number, got {show(value)}")
        try:
            x = float(value)
        except OverflowError:  # an integer beyond float64
            x = math.inf
        if not math.isfinite(x):
            raise self.fail(path, f"not a finite number: {show(value)}")
        if positive and x <= 0:
            raise self.fail(path, f"must be > 0, got {show(value)}")
        return x

    def integer(self, value: Any, path: str) -> int:
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or (
            value <= 0
        ):
            raise self.fail(path, f"expected a positive integer, got {show(value)}")
        return int(value)

    def string(self, value: Any, path: str) -> str:
        if not isinstance(value, str):
            raise self.fail(path, f"expected a string, got {show(value)}")
        return value

    def array(self, value: Any, path: str, width: int | None = None) -> np.ndarray:
        """A JSON array of numbers (``width`` None) or of ``width``-number rows, or ``@f.npy``."""
        origin = ""
        if isinstance(value, str) and value.startswith("@"):
            origin = f" in {value[1:]!r}"
            value = self._npy(value[1:], path)
        if isinstance(value, np.ndarray):
            if not np.issubdtype(value.dtype, np.number) or np.iscomplexobj(value):
                raise self.fail(path, f"array of {value.dtype} values{origin}, expected numbers")
            arr = value.astype(np.float64)
            if width is None and arr.ndim != 1 or width is not None and (
                arr.ndim != 2 or arr.shape[1] != width
            ):
                raise self.fail(path, f"array of shape {arr.shape}, expected "
                                + ("(n,)" if width is None else f"(n, {width})"))
        else:
            if not isinstance(value, list) or not value:
                raise self.fail(path, f"expected a non-empty array, got {show(value)}")
            rows = []
            for i, item in enumerate(value):
                if width is None:
                    rows.append(self.number(item, f"{path}[{i}]"))
                else:
                    if not isinstance(item, list) or len(item) != width:
                        raise self.fail(
                            f"{path}[{i}]", f"expected {width} numbers, got {show(item)}"
                        )
                    rows.append([self.number(x, f"{path}[{i}][{j}]") for j, x in enumerate(item)])
            arr = np.asarray(rows, dtype=np.float64)
        bad = np.argwhere(~np.isfinite(arr))
        if bad.size:
            idx = "".join(f"[{int(k)}]" for k in bad[0])
            raise self.fail(f"{path}{idx}",
                            f"not a finite number: {float(arr[tuple(bad[0])])!r}")
        return arr

    def _npy(self, name: str, path: str) -> np.ndarray:
        """The array of an ``.npy`` file, its header checked before anything is allocated: a
        regular file (a FIFO or a device blocks or never ends), at most
        :data:`~orthorect.scene.limits.MAX_ARRAY_VALUES` values, and no more than it holds."""
        file = (self.base / name) if self.base else Path(name)

        def bad(message: str) -> SceneError:
            return self.fail(path, f"array file {str(file)!r}: {message}")

        try:
            st = file.stat()
            if not stat.S_ISREG(st.st_mode):
                raise bad("not a regular file")
            with open(file, "rb") as fh:
                try:
                    version = np.lib.format.read_magic(fh)
                    read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                            else np.lib.format.read_array_header_2_0)
                    shape, _, dtype = read(fh)
                except Exception as exc:  # noqa: BLE001 - numpy's header parser raises
                    # ValueError, EOFError, tokenize's TokenError, SyntaxError ...
                    raise bad(f"not an .npy array ({type(exc).__name__}: {exc})") from None
                count = math.prod(shape)
                if count > MAX_ARRAY_VALUES:
                    raise bad(f"declares {count} values (shape {shape}), more than a scene "
                              f"holds (at most {MAX_ARRAY_VALUES})")
                held = st.st_size - fh.tell()
                if count * dtype.itemsize > held:
                    raise bad(f"declares {count} values of {dtype} (shape {shape}) but holds "
                              f"{held} bytes")
                fh.seek(0)
                return np.load(fh, allow_pickle=False)
        except SceneError:
            raise
        except (OSError, ValueError, EOFError) as exc:  # ValueError: a bad header, a NUL byte
            why = getattr(exc, "strerror", None) or exc
            raise self.fail(path, f"cannot read array file {str(file)!r}: {why}") from None

    def increasing(self, times: np.ndarray, path: str) -> None:
        steps = np.diff(times)
        bad = np.flatnonzero(~(steps > 0))
        if bad.size:
            i = int(bad[0]) + 1
            raise self.fail(
                f"{path}[{i}]",
                f"times not increasing: {float(times[i])!r} follows {float(times[i - 1])!r}",
            )

    def interpolation(self, value: Any, path: str, allowed: tuple[str, ...]) -> Interpolation:
        name = self.string(value, path)
        m = re.fullmatch(r"lagrange(\d*)", name)
        if m and "lagrange" in allowed:
            order = int(m.group(1)) if m.group(1) else 8
            if order < 2:
                raise self.fail(path, f"Lagrange interpolation needs N >= 2, got {name!r}")
            return Interpolation("lagrange", order)
        if name in allowed and name != "lagrange":
            return Interpolation(name)
        names = ", ".join("lagrangeN" if a == "lagrange" else a for a in allowed)
        raise self.fail(path, f"unknown interpolation {name!r} (expected one of {names})")
