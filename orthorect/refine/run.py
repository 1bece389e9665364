"""A refinement run: a method of :mod:`.methods` fitted, and the model before and after it.

The caller opens the model and saves the refined one (``orthorect refine`` does both). The
report depends on the kind of model the method refines (:data:`REPORTS`): a scene model gets
seed 000's tables (ground and image errors of the control and check points at their own
heights, :mod:`.report`) and a Markdown twin of the JSON; an RPC gets the image RMSE of its
control points after and of its check points before and after.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..gcps import GcpSet
from ..geomodel import GeoModel
from ..io.outputs import write_json, write_text
from .methods import find_method, refine
from .report import markdown_table, point_report


def _scene_report(before: GeoModel, after: GeoModel, g: GcpSet, method: str, extra: dict,
                  names: tuple[str, str]) -> dict:
    return {
        "model": names[0], "gcps": names[1], "method": method, **extra,
        "before": {"control": point_report(before, g.control),
                   "check": point_report(before, g.check)},
        "after": {"control": point_report(after, g.control),
                  "check": point_report(after, g.check)},
    }


def _scene_markdown(rep: dict) -> str:
    return (f"# {rep['method']} on {rep['model']}\n\n"
            + markdown_table("check points, before", rep["before"]["check"]) + "\n"
            + markdown_table("check points, after", rep["after"]["check"]) + "\n"
            + markdown_table("control points, after", rep["after"]["control"]))


def image_rmse(model: GeoModel, g: GcpSet) -> float:
    """2-D RMSE (px) of the points' projections against their image coordinates (NaN if none)."""
    if len(g) == 0:
        return float("nan")
    pl, ps = model.to_image(g.lon, g.lat, g.height)
    return float(np.sqrt(np.mean((pl - g.line) ** 2 + (ps - g.sample) ** 2)))


def _bias_report(before: GeoModel, after: GeoModel, g: GcpSet, method: str, extra: dict,
                 names: tuple[str, str]) -> dict:
    return {"rpc": names[0], "model": names[0], "gcps": names[1], "method": method, **extra,
            "control": {"n": len(g.control), "rmse_px": image_rmse(after, g.control)},
            "check": {"n": len(g.check)}, "check_before_px": image_rmse(before, g.check),
            "check_after_px": image_rmse(after, g.check),
            "before": {"control": point_report(before, g.control),
                       "check": point_report(before, g.check)},
            "after": {"control": point_report(after, g.control),
                      "check": point_report(after, g.check)}}


#: per model kind: the report of its methods' runs, and the report's Markdown twin (or None)
REPORTS: dict[str, tuple[Callable[..., dict], Callable[[dict], str] | None]] = {
    "rigorous": (_scene_report, _scene_markdown),
    "rpc": (_bias_report, _scene_markdown),
}


def run_refine(model: GeoModel, gcps: GcpSet, method: str, robust: bool = False,
               names: tuple[str, str] | None = None, **options) -> tuple[GeoModel, dict]:
    """``(refined model, report)``: :func:`~orthorect.refine.methods.refine` and the report of
    the model before and after. ``names``: what the report calls the model and the GCP file
    (default: ``model.name``, ``gcps.source``)."""
    refined, extra = refine(model, gcps, method, robust=robust, **options)
    build, _ = REPORTS[find_method(method).kind]
    return refined, build(model, refined, gcps, method, extra,
                          names or (model.name, gcps.source))


def write_report(rep: dict, path: str | os.PathLike) -> None:
    """The report as JSON at ``path``, and its Markdown twin beside it (``.md``) where the
    method's model kind has one."""
    write_json(path, rep)
    _, markdown = REPORTS[find_method(rep["method"]).kind]
    if markdown is not None:
        write_text(Path(path).with_suffix(".md"), markdown(rep))
