"""The batch report: totals over the jobs' results, the JSON file and its Markdown twin."""

from __future__ import annotations

import os
from pathlib import Path

REPORT_FORMAT = "orthorect-batch-report/1"


def summarise(results: list[dict], wall: float, mode: str) -> dict:
    """Totals: jobs ok / failed / skipped, wall and job seconds, output Mpx, Mpx/s, scenes per
    hour, the largest grid error; ``mode``: how the jobs ran."""
    ran = [r for r in results if r["status"] == "ok"]
    mpx = sum(r["width"] * r["height"] for r in ran) / 1e6
    errs = [r["grid_error_max_px"] for r in results if r.get("grid_error_max_px") is not None]
    return {
        "jobs": len(results), "ok": len(ran),
        "failed": sum(r["status"] == "failed" for r in results),
        "skipped": sum(r["status"] == "skipped" for r in results),
        "interrupted": sum(r["status"] == "interrupted" for r in results),
        "execution": mode, "wall_seconds": wall,
        "job_seconds": sum(r["seconds"] or 0.0 for r in ran),
        "output_mpx": mpx, "mpx_per_s": mpx / wall if wall > 0 else None,
        "scenes_per_hour": len(ran) / wall * 3600 if wall > 0 else None,
        "grid_error_max_px": max(errs) if errs else None,
    }


def fmt(v, spec: str = ".3f") -> str:
    """``v`` formatted, or nothing when None."""
    return "" if v is None else format(v, spec)


def markdown(report: dict, picture: str | None = None) -> str:
    """The report as Markdown; ``picture``: the footprint map's file name, shown first."""
    t = report["totals"]
    lines = [
        "# Batch report", "",
        f"{t['jobs']} jobs: {t['ok']} ok, {t['failed']} failed, {t['skipped']} skipped "
        f"(resume), {t.get('interrupted', 0)} interrupted; {t['execution']}; "
        f"wall {t['wall_seconds']:.2f} s, "
        f"{fmt(t['mpx_per_s'], '.2f')} Mpx/s, {fmt(t['scenes_per_hour'], '.0f')} scenes/hour; "
        f"grid error max {fmt(t['grid_error_max_px'], '.4f')} px.", "",
        "| job | status | seconds | Mpx/s | size | tile tasks | grid error max (px) | error |",
        "|---|---|---:|---:|---|---:|---:|---|",
    ]
    if picture:
        lines[2:2] = [f"![footprints of the outputs]({picture})", ""]
    for r in report["jobs"]:
        size = f"{r['width']} x {r['height']}" if r.get("width") else ""
        err = (r.get("error") or "").replace("|", "\\|").replace("\n", " ")
        lines.append(f"| {r['id']} | {r['status']} | {fmt(r['seconds'], '.2f')} | "
                     f"{fmt(r['mpx_per_s'], '.2f')} | {size} | {r.get('tile_tasks') or ''} | "
                     f"{fmt(r['grid_error_max_px'], '.4f')} | {err} |")
    return "\n".join(lines) + "\n"


def write_report(report: dict, path: str | os.PathLike) -> Path:
    """The report as JSON at ``path`` and as Markdown beside it (``.md``); returns the latter."""
    from ..io.outputs import write_json, write_text

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    write_json(p, report, default=str)
    md = p.with_suffix(".md")
    write_text(md, markdown(report, _footprint_map(report, p)))
    return md


def _footprint_map(report: dict, p: Path) -> str | None:
    """The outputs' footprints drawn beside the report (``NAME-footprints.png``, matplotlib);
    its file name, or None when no job wrote an output (or drawing failed: said, not fatal)."""
    if not any(r.get("status") == "ok" and r.get("bounds") for r in report["jobs"]):
        return None
    import logging

    from ..plots import footprint_map

    png = p.with_name(p.stem + "-footprints.png")
    try:
        footprint_map(png, report["jobs"])
    except Exception as exc:  # noqa: BLE001 - a picture must not fail the finished batch
        logging.getLogger("orthorect.batch").warning("batch report: no footprint map (%s)",
                                                     exc)
        return None
    return png.name
