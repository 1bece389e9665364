"""The jobs of a batch: from a manifest (CSV or JSON) or from a glob of images and path patterns
(see docs/batch.md); validated whole before anything runs."""

from __future__ import annotations

import csv
import glob
import json
import os
from pathlib import Path

from .job import KNOWN_KEYS, Job, ManifestError, normalise_key, validate


def _normalise_keys(row: dict) -> dict:
    return {normalise_key(k): v for k, v in row.items()}


def _json_rows(text: str, name: str) -> list[tuple[str, dict]]:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ManifestError(f"{name}: not valid JSON: {exc}") from None
    except RecursionError:
        raise ManifestError(f"{name}: JSON nested too deeply to be a manifest") from None
    if not isinstance(data, list):
        raise ManifestError(f"{name}: expected a JSON list of objects (one per job)")
    rows = []
    for i, item in enumerate(data, start=1):
        if not isinstance(item, dict):
            raise ManifestError(f"{name} row {i}: expected an object, got {item!r}")
        rows.append((f"{name} row {i}", _normalise_keys(item)))
    return rows


def _csv_rows(text: str, name: str) -> list[tuple[str, dict]]:
    try:
        return _csv_table(text, name)
    except csv.Error as exc:  # a NUL byte, a cell beyond csv's field size limit
        raise ManifestError(f"{name}: not a CSV file: {exc}") from None


def _csv_table(text: str, name: str) -> list[tuple[str, dict]]:
    reader = csv.DictReader(text.splitlines())
    if not reader.fieldnames:
        raise ManifestError(f"{name}: empty manifest (expected a header row)")
    header = [normalise_key(k) for k in reader.fieldnames]
    unknown = [k for k in header if k not in KNOWN_KEYS]
    if unknown:
        raise ManifestError(f"{name} header, key {unknown[0]!r}: unknown column; expected "
                            "one of " + ", ".join(KNOWN_KEYS)
                            + (f" (also unknown: {', '.join(unknown[1:])})"
                               if unknown[1:] else ""))
    return [(f"{name} row {i} (line {reader.line_num})", _normalise_keys(item))
            for i, item in enumerate(reader, start=1)]


def read_manifest(path: str | os.PathLike, out_dir: str | os.PathLike | None,
                  defaults: dict | None = None) -> list[Job]:
    """Jobs from a CSV (header row) or JSON (a list of objects) manifest; validated whole."""
    p = Path(path)
    name = p.name
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise ManifestError(f"{path}: cannot read the manifest: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ManifestError(f"{path}: not a UTF-8 text file (byte {exc.start}: "
                            f"{exc.object[exc.start:exc.start + 1]!r})") from None
    if p.suffix.lower() == ".json" or text.lstrip().startswith("["):
        rows = _json_rows(text, name)
    else:
        rows = _csv_rows(text, name)
    if not rows:
        raise ManifestError(f"{name}: no jobs")
    return validate(rows, p.resolve().parent, Path(out_dir).resolve() if out_dir else None,
                    defaults or {})


def _fixed_prefix(pattern: str) -> str:
    parts = Path(pattern).parts
    fixed = []
    for part in parts[:-1]:
        if glob.has_magic(part):
            break
        fixed.append(part)
    return str(Path(*fixed)) if fixed else "."


def pattern_fields(path: str, prefix: str) -> dict:
    """The ``str.format`` fields of one matched image (``{path}``, ``{dir}``, ``{name}``,
    ``{stem}``, ``{ext}``, ``{parent}``, ``{reldir}``: relative to the glob's fixed
    ``prefix``)."""
    p = Path(path)
    return {"path": str(p), "dir": str(p.parent), "name": p.name, "stem": p.stem,
            "ext": p.suffix, "parent": p.parent.name or ".",
            "reldir": os.path.relpath(p.parent, prefix)}


def _fill(pattern: str, fields: dict, key: str, where: str) -> str:
    try:
        return pattern.format(**fields)
    except KeyError as exc:
        raise ManifestError(f"{where}, key {key!r}: unknown field {{{exc.args[0]}}} in "
                            f"{pattern!r}; known: " + ", ".join(f"{{{k}}}" for k in fields)
                            ) from None
    except (ValueError, IndexError) as exc:
        raise ManifestError(f"{where}, key {key!r}: bad pattern {pattern!r}: {exc}") from None


def glob_jobs(pattern: str, out_dir: str | os.PathLike, model_pattern: str | None,
              rpc_pattern: str | None, dem: str, geoid: str | None, out_pattern: str,
              defaults: dict | None = None) -> list[Job]:
    """Jobs for each image matching ``pattern``, the other paths filled from the match."""
    if (model_pattern is None) == (rpc_pattern is None):
        raise ManifestError("give exactly one of --model-pattern and --rpc-pattern")
    matches = sorted(glob.glob(os.path.expanduser(pattern), recursive=True))
    matches = [m for m in matches if os.path.isfile(m)]
    if not matches:
        raise ManifestError(f"no image matches {pattern!r}")
    prefix = _fixed_prefix(os.path.expanduser(pattern))
    rows = []
    for m in matches:
        f = pattern_fields(m, prefix)
        row = {"image": m, "dem": _fill(dem, f, "dem", m), "out": _fill(out_pattern, f, "out", m)}
        if model_pattern is not None:
            row["model"] = _fill(model_pattern, f, "model", m)
        else:
            row["rpc"] = _fill(rpc_pattern, f, "rpc", m)
        if geoid:
            row["geoid"] = _fill(geoid, f, "geoid", m)
        rows.append((m, row))
    return validate(rows, Path.cwd(), Path(out_dir).resolve(), defaults or {})
