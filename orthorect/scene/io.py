"""``orthorect-scene/1`` files: :func:`load` (read and validate), :func:`save` (atomically)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..errors import SceneError
from .model import SceneModel, from_dict, to_dict

__all__ = ["load", "save"]


def load(path: str | os.PathLike) -> SceneModel:
    """Read and validate an ``orthorect-scene/1`` file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not a UTF-8 text file (is it the image rather than its "
                         "scene model?)") from None
    try:
        raw = json.loads(text)
        return from_dict(raw, source=str(path), base=path.parent)
    except json.JSONDecodeError as exc:
        raise SceneError(f"{path}: not valid JSON: {exc.msg} at line {exc.lineno} "
                         f"column {exc.colno}") from None
    except RecursionError:
        raise SceneError(f"{path}: JSON nested too deeply to be a scene model") from None


def save(scene: SceneModel, path: str | os.PathLike) -> None:
    """Write a scene file atomically (temporary name, then rename)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        try:
            text = json.dumps(to_dict(scene), indent=1, allow_nan=False)
        except ValueError as exc:
            raise SceneError(f"{path}: cannot write a non-finite number ({exc})") from None
        tmp.write_text(text + "\n", encoding="utf-8")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
