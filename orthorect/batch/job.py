"""A batch job: one scene with absolute paths and its full option set, built and validated from
one row of a manifest or one match of a glob (see docs/batch.md)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UsageError
from ..ortho.options import OptionError, check_together
from .values import OPTION_PARSERS, ORTHO_DEFAULTS

PATH_KEYS = ("image", "model", "rpc", "dem", "geoid", "out")
KNOWN_KEYS = ("id",) + PATH_KEYS + tuple(OPTION_PARSERS)
ALIASES = {"dem_resampling": "dem-resampling", "creation_options": "co"}


class ManifestError(UsageError):
    """Errors found in the jobs before any work: each names the row and the key (exit 2)."""

    @property
    def message(self) -> str:  # (as click's exceptions have it: it was one)
        return str(self)


@dataclass
class Job:
    """One scene: absolute paths, the full option set, where it came from (for messages)."""

    id: str
    where: str  # "jobs.csv row 3" / "scenes/s1/image.tif"
    image: str
    dem: str
    out: str
    model: str | None = None
    rpc: str | None = None  # a path, or "@image"
    geoid: str | None = None
    options: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("id", "where", "image", "model", "rpc", "dem",
                                              "geoid", "out", "options")}


def _is_empty(v: object) -> bool:
    return v is None or (isinstance(v, str) and not v.strip())


def _resolve(p: str, base: Path) -> str:
    q = Path(os.path.expanduser(p))
    return str((q if q.is_absolute() else base / q).resolve())


def normalise_key(key: object) -> str:
    """A manifest key as :data:`KNOWN_KEYS` spell it (lower case, aliases resolved)."""
    k = str(key).strip().lower() if key is not None else "<extra cells>"
    return ALIASES.get(k, k)


def _paths(vals: dict, base: Path, out_dir: Path | None, err) -> dict:
    """The row's paths, absolute: inputs under ``base`` (and present), ``out`` under
    ``out_dir``."""
    paths: dict = {}
    for key in PATH_KEYS:
        if key not in vals:
            continue
        v = vals[key]
        if not isinstance(v, str) or "\x00" in v:
            err(key, f"expected a path, got {v!r}")
            continue
        if key == "rpc" and v.strip() == "@image":
            paths[key] = "@image"
            continue
        if key == "out":
            if out_dir is None and not Path(v).is_absolute():
                err(key, f"relative output {v!r} needs --out-dir")
                continue
            paths[key] = _resolve(v, out_dir or base)
            continue
        p = _resolve(v.strip(), base)
        if not os.path.exists(p):
            err(key, f"no such file: {p}")
        elif os.path.isdir(p):
            err(key, f"is a folder, not a file: {p}")
        paths[key] = p
    return paths


def build_job(row: dict, where: str, base: Path, out_dir: Path | None, defaults: dict
              ) -> tuple[Job | None, list[str]]:
    """A Job from one manifest row (keys already normalised), or the row's errors."""
    errs: list[str] = []

    def err(key: str, msg: str) -> None:
        errs.append(f"{where}, key {key!r}: {msg}")

    for key in row:
        if key not in KNOWN_KEYS:
            err(key, "unknown key; expected one of " + ", ".join(KNOWN_KEYS))
    vals = {k: v for k, v in row.items() if not _is_empty(v)}
    for key in ("image", "dem", "out"):
        if key not in vals:
            err(key, "missing (required)")
    if ("model" in vals) == ("rpc" in vals):
        err("model" if "model" not in vals else "rpc",
            "give exactly one of 'model' and 'rpc'")
    paths = _paths(vals, base, out_dir, err)
    options = dict(ORTHO_DEFAULTS)
    options.update(defaults)
    for key, parse in OPTION_PARSERS.items():
        if key in vals:
            try:
                options[key] = parse(vals[key])
            except ValueError as exc:
                err(key, getattr(exc, "detail", str(exc)))
    if not errs:
        try:  # the rules between options (ortho/options.py): nodata of the type, COG tiles
            check_together(options)
        except OptionError as exc:
            err(exc.key or "nodata", exc.detail)
    if errs:
        return None, errs
    job_id = str(vals.get("id") or (os.path.relpath(paths["out"], out_dir) if out_dir
                                    else paths["out"]))
    return Job(id=job_id, where=where, image=paths["image"], dem=paths["dem"], out=paths["out"],
               model=paths.get("model"), rpc=paths.get("rpc"), geoid=paths.get("geoid"),
               options=options), []


def _inputs_index(inputs: dict[str, str]):
    """``where(path)``: the input (its ``where``) that ``path`` names -- the same resolved path,
    or the same inode (a hard link) -- or None; :func:`~orthorect.io.outputs.same_file` for
    every input at once (one look-up per output, not one per output and input)."""
    by_path = {str(Path(p).resolve()): w for p, w in inputs.items()}
    by_inode = {}
    for p, w in inputs.items():
        try:
            st = os.stat(p)
        except OSError:
            continue
        by_inode.setdefault((st.st_dev, st.st_ino), w)

    def where(path: str) -> str | None:
        hit = by_path.get(str(Path(path).resolve()))
        if hit is None:
            try:
                st = os.stat(path)
            except OSError:
                return None
            hit = by_inode.get((st.st_dev, st.st_ino))
        return hit

    return where


def validate(rows: list[tuple[str, dict]], base: Path, out_dir: Path | None, defaults: dict
             ) -> list[Job]:
    """The jobs of ``(where, row)`` rows, or one :class:`ManifestError` with every row's errors
    (and any two jobs writing one output)."""
    jobs, errs = [], []
    for where, row in rows:
        job, e = build_job(row, where, base, out_dir, defaults)
        errs.extend(e)
        if job is not None:
            jobs.append(job)
    inputs = {p: f"{j.where}, key {k!r}" for j in jobs
              for k, p in (("image", j.image), ("model", j.model), ("rpc", j.rpc),
                           ("dem", j.dem), ("geoid", j.geoid)) if p and p != "@image"}
    root = (out_dir or base).resolve()
    seen: dict[str, str] = {}
    is_input = _inputs_index(inputs)
    for j in jobs:
        hit = is_input(j.out)
        if hit is not None:
            errs.append(f"{j.where}, key 'out': {j.out} is the input of {hit}; an input is "
                        "never overwritten")
        if not Path(j.out).resolve().is_relative_to(root):
            errs.append(f"{j.where}, key 'out': {j.out} is outside "
                        f"{'--out-dir' if out_dir else 'the manifest folder'} {root}")
        if j.out in seen:
            errs.append(f"{j.where}, key 'out': {j.out} is also the output of {seen[j.out]}")
        else:
            seen[j.out] = j.where
    if errs:
        n = len(errs)
        more = f"\n  ... and {n - 50} more" if n > 50 else ""
        raise ManifestError(f"{n} error{'s' if n > 1 else ''} in the jobs, nothing was run:\n  "
                            + "\n  ".join(errs[:50]) + more)
    return jobs
