"""The refinement methods, one table of them (:data:`METHODS`), and :func:`refine`, which fits one.

Every method refines one kind of :class:`~orthorect.geomodel.GeoModel` (its ``kind``) from the
control points of a :class:`~orthorect.gcps.GcpSet` (check points never enter a fit):

============  =========  ==================================================================
method        kind       what is fitted
============  =========  ==================================================================
los-affine    rigorous   seed 000 eq. 14: ``ψ' = ψ + a + b·line + c·sample`` (≥ 3 points)
los-shift     rigorous   seed 000 eq. 14 with a constant ``g = a`` (≥ 1 point)
qde           rigorous   seed 001: exterior orientation from GCPs alone, Tikhonov + GCV (≥ 6)
qde-ls        rigorous   the same model by plain least squares (≥ 6)
qde-ridge     rigorous   the same by generalised ridge (≥ 6; σ̂² needs 7)
qde-ym        rigorous   13 unknowns with the unit-quaternion condition (≥ 7)
shift         rpc        Grodecki & Dial image-space bias: a shift (≥ 1 point)
affine        rpc        Grodecki & Dial image-space bias: an affine map (≥ 3 points)
============  =========  ==================================================================
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .errors import RefineError

if TYPE_CHECKING:  # pragma: no cover
    from ..gcps import GcpSet
    from ..geomodel import GeoModel


@dataclass(frozen=True)
class Method:
    """A refinement method: its name, the model kind it refines and its fit.

    ``fit(model, gcps, name, robust=False, **options) -> (refined model, report fields)``. The
    fits import what they use when called: the table itself is read at every start of the CLI.
    ``robust``: whether the fit can reject outliers (RANSAC).
    """

    name: str
    kind: str
    fit: Callable[..., tuple[GeoModel, dict]]
    summary: str
    robust: bool = False


def _los(model: GeoModel, gcps: GcpSet, method: str, robust: bool = False, **options
         ) -> tuple[GeoModel, dict]:
    """Seed 000's LOS correction (:func:`~orthorect.refine.los.fit_los`, its ``options``)."""
    from ..model.sensor import SensorModel
    from .los import fit_los

    f = fit_los(model.scene, gcps, method, robust=robust, **options)
    return SensorModel(f.scene), {"rejected": f.rejected, "psi_x": f.psi_x.tolist(),
                                  "psi_y": f.psi_y.tolist()}


def _qde(model: GeoModel, gcps: GcpSet, method: str, robust: bool = False, **options
         ) -> tuple[GeoModel, dict]:
    """Seed 001's exterior orientation (:func:`~orthorect.refine.qde.fit_qde`, its ``options``);
    a fit that does not converge is an error here."""
    from ..model.sensor import SensorModel
    from .qde import fit_qde, to_scene

    if robust:
        raise RefineError(robust_refused(method))
    res = fit_qde(model.scene, gcps, method=method, **options)
    if not res.converged:
        from .qde_solvers import NOT_CONVERGED

        why = (res.message or "").removeprefix(NOT_CONVERGED + ": ")
        if res.iterations == 0 and why:  # refused before iterating (too few points ...)
            raise RefineError(f"{gcps.source}: {method}: {why}")
        raise RefineError(f"{gcps.source}: {method} did not converge (不收敛) after "
                          f"{res.iterations} iterations" + (f": {why}" if why else ""))
    return SensorModel(to_scene(res, model.scene)), {"iterations": res.iterations}


def _rpc_bias(model: GeoModel, gcps: GcpSet, method: str, robust: bool = False
              ) -> tuple[GeoModel, dict]:
    """RPC bias compensation (:func:`~orthorect.rpc.bias.fit_bias`). It has no robust mode:
    ``robust`` is refused (it was silently ignored once)."""
    from ..rpc.bias import fit_bias

    if robust:
        raise RefineError(robust_refused(method))
    fixed = fit_bias(model, gcps, method)
    return fixed, {"bias": fixed.bias.tolist()}


METHODS: dict[str, Method] = {m.name: m for m in (
    Method("los-affine", "rigorous", _los, "seed 000 LOS correction, a + b·line + c·sample",
           robust=True),
    Method("los-shift", "rigorous", _los, "seed 000 LOS correction, a constant", robust=True),
    Method("qde", "rigorous", _qde, "seed 001 QDE exterior orientation, Tikhonov + GCV"),
    Method("qde-ls", "rigorous", _qde, "the QDE model by least squares"),
    Method("qde-ridge", "rigorous", _qde, "the QDE model by generalised ridge estimation"),
    Method("qde-ym", "rigorous", _qde, "13 unknowns, unit-quaternion condition"),
    Method("shift", "rpc", _rpc_bias, "RPC image-space bias compensation, a shift"),
    Method("affine", "rpc", _rpc_bias, "RPC image-space bias compensation, affine"),
)}


def find_method(name: str) -> Method:
    """The table's entry for ``name``; :class:`RefineError` naming the known ones if none."""
    try:
        return METHODS[name]
    except KeyError:
        raise RefineError(f"unknown refinement method {name!r} (expected one of "
                          f"{', '.join(METHODS)})") from None


def robust_refused(method: str) -> str:
    """The message for a robust fit asked of a method that has none."""
    return (f"--robust (outlier rejection) is implemented for "
            f"{', '.join(n for n, m in METHODS.items() if m.robust)} only, not {method}")


def methods_for(kind: str) -> list[str]:
    """The names of the methods that refine models of ``kind``, in the table's order."""
    return [name for name, m in METHODS.items() if m.kind == kind]


def refine(model: GeoModel, gcps: GcpSet, method: str, robust: bool = False, **options
           ) -> tuple[GeoModel, dict]:
    """``(refined model, report fields)``: ``method`` fitted to the control points of
    ``gcps``. ``robust``: reject outliers (the LOS methods; refused by QDE, ignored by the RPC
    bias). ``options`` go to the method's fit (``threshold_m``/``seed`` for LOS,
    ``use_nominal``/``initial`` for QDE). A method meant for another model kind is refused."""
    m = find_method(method)
    if model.kind != m.kind:
        raise RefineError(f"{model.name}: refinement method {method!r} applies to models of "
                          f"kind {m.kind!r}, this one is of kind {model.kind!r}")
    return m.fit(model, gcps, method, robust=robust, **options)
