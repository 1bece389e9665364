"""Outputs that never destroy an input: checked before any work, named by the user's own path.

Every command names its inputs and outputs by option; :func:`check_outputs` refuses an output that
is one of the inputs (resolved through links, or the same file under another name), two outputs
on one path, an existing output unless ``--overwrite`` (rio's convention), and an output whose
folder is missing or not writable. :func:`remove_stale_parts` removes what a killed run of the
same output left behind (the temporaries of :func:`orthorect.io.raster.atomic_path`).
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
from collections.abc import Iterator
from pathlib import Path

from ..errors import UsageError


class OutputError(UsageError):
    """An output path that cannot be used: a usage error (exit status 2), nothing was done."""


def part_name(path: str | os.PathLike, pid: int | None = None) -> Path:
    """The temporary sibling a run of process ``pid`` writes ``path`` under."""
    path = Path(path)
    return path.with_name(f".{path.name}.part-{os.getpid() if pid is None else pid}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # a process of another user
        return True
    return True


def remove_stale_parts(path: str | os.PathLike, only_dead: bool = True) -> list[Path]:
    """Remove the temporaries of ``path`` left by runs that died (their process is gone; with
    ``only_dead=False`` every one of them: a batch job owns its output). Returns them."""
    path = Path(path)
    gone = []
    for p in path.parent.glob(f".{glob.escape(path.name)}.part-*"):
        pid_text = p.name.rsplit(".part-", 1)[1].split(".", 1)[0]
        if only_dead and pid_text.isdigit() and (int(pid_text) == os.getpid()
                                                 or _alive(int(pid_text))):
            continue
        try:
            p.unlink()
            gone.append(p)
        except OSError:
            pass
    return gone


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether two paths name one file: the same resolved path, or (both existing) the same
    inode (a hard link, a bind mount)."""
    pa, pb = Path(a), Path(b)
    if pa.resolve() == pb.resolve():
        return True
    try:
        return pa.exists() and pb.exists() and os.path.samefile(pa, pb)
    except OSError:
        return False


def check_outputs(outputs: dict[str, str | os.PathLike | None],
                  inputs: dict[str, str | os.PathLike | None], overwrite: bool = False,
                  ) -> None:
    """Refuse unusable outputs before any work (see the module docstring).

    ``outputs`` and ``inputs`` map an option name (``--out``, ``--dem``, ``IMAGE``) to a path
    (None: not given). Raises :class:`OutputError` naming the option and the path.
    """
    outs = {k: v for k, v in outputs.items() if v is not None and str(v) != "-"}
    ins = {k: v for k, v in inputs.items() if v is not None and str(v) != "-"}
    seen: dict[str, str] = {}
    for opt, path in outs.items():
        for iopt, ipath in ins.items():
            if same_file(path, ipath):
                raise OutputError(f"{opt} {path}: that is the input {iopt} ({ipath}); "
                                  "write the output elsewhere")
        key = str(Path(path).resolve())
        if key in seen:
            raise OutputError(f"{opt} {path}: the same file as {seen[key]}; give each output "
                              "its own path")
        seen[key] = opt
        p = Path(path)
        if p.is_dir():
            raise OutputError(f"{opt} {path}: a folder; give a file name")
        if p.exists() and not overwrite:
            raise OutputError(f"{opt} {path}: exists; give --overwrite to replace it")
        folder = p.parent if str(p.parent) else Path(".")
        if not folder.is_dir():
            raise OutputError(f"{opt} {path}: the folder {folder} does not exist")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise OutputError(f"{opt} {path}: the folder {folder} is not writable")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary sibling of ``path``; rename it onto ``path`` only on success.

    Temporaries of ``path`` that a killed run left (their process is gone) are removed first.
    """
    path = Path(path)
    remove_stale_parts(path)
    tmp = part_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: str | os.PathLike, text: str) -> None:
    """A text file (UTF-8), written whole or not at all (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_json(path: str | os.PathLike, doc, default=None) -> None:
    """A JSON document (indented, a final newline), written whole or not at all; ``default``
    as :func:`json.dumps` takes it."""
    write_text(path, json.dumps(doc, indent=1, default=default) + "\n")
