"""``orthorect devices`` (the OpenCL platforms and devices, and the one a run would choose) and
``orthorect --version`` (GDAL, PROJ, pyopencl, the OpenCL platforms: :mod:`orthorect.versions`)."""

from __future__ import annotations

import json

import click

from .options import threads_option


def device_rows(errors: list | None = None) -> list[dict]:
    """Every OpenCL device: its ``P:D`` index (what ``--device`` takes), platform and its
    version, name, type, OpenCL version, doubles, compute units, memory, and whether it is
    the one :func:`orthorect.engine.device.choose_device` picks (``--device`` /
    ``ORTHORECT_DEVICE`` honoured); why none is chosen goes into ``errors``."""
    import pyopencl as cl

    from ..engine.device import DeviceError, choose_device

    try:
        chosen = choose_device(None)
    except DeviceError as exc:
        chosen = None
        if errors is not None:
            errors.append(str(exc))
    try:
        platforms = cl.get_platforms()
    except cl.Error:  # no ICD at all: choose_device said so already
        platforms = []
    rows = []
    for pi, p in enumerate(platforms):
        try:
            devs = p.get_devices()
        except cl.Error:
            devs = []
        for di, d in enumerate(devs):
            rows.append({
                "index": f"{pi}:{di}", "platform": p.name.strip(),
                "platform_version": p.version.strip(), "device": d.name.strip(),
                "type": _kind(d.type),
                "opencl": d.version.strip(), "driver": d.driver_version.strip(),
                "doubles": bool(d.double_fp_config), "compute_units": d.max_compute_units,
                "global_mem_mib": d.global_mem_size // 2**20,
                "max_alloc_mib": d.max_mem_alloc_size // 2**20,
                "chosen": chosen is not None and d.int_ptr == chosen.int_ptr,
            })
    return rows


def _kind(t: int) -> str:
    import pyopencl as cl

    for name in ("GPU", "CPU", "ACCELERATOR"):
        if t & getattr(cl.device_type, name):
            return name.lower()
    return "other"


def print_version(ctx: click.Context, param: click.Parameter, value: bool) -> None:
    """``--version``: one line per component."""
    if not value or ctx.resilient_parsing:
        return
    from ..versions import versions

    v = versions()
    click.echo(f"orthorect {v['orthorect']} (Python {v['python']})")
    click.echo(f"GDAL {v['gdal']} (rasterio {v.get('rasterio', '-')}), PROJ {v['proj']} "
               f"(pyproj {v.get('pyproj', '-')}), pyopencl {v['pyopencl']}")
    for p in v["opencl"]:
        click.echo(f"OpenCL platform {p}")
    ctx.exit()


@click.command()
@click.option("--json", "as_json", is_flag=True, help="As JSON (one object per device).")
@threads_option()
def devices(as_json: bool) -> None:
    """List the OpenCL platforms and devices: the index --device takes (P:D), doubles (the
    geometry needs them), compute units, memory; '*' marks the one a run would choose
    (--device, then ORTHORECT_DEVICE, then the first GPU with doubles, then any device with
    doubles)."""
    errors: list[str] = []
    rows = device_rows(errors)
    if as_json:
        click.echo(json.dumps(rows, indent=1))
        return
    if not rows:
        from ..engine.device import INSTALL_HINT

        raise click.ClickException(INSTALL_HINT)
    for r in rows:
        mark = "*" if r["chosen"] else " "
        click.echo(f"{mark} {r['index']}  {r['platform']} / {r['device']}  [{r['type']}, "
                   f"{r['opencl']}, {r['compute_units']} compute units, "
                   f"{r['global_mem_mib']} MiB, doubles {'yes' if r['doubles'] else 'no'}]")
        click.echo(f"        platform {r['platform_version']}; driver {r['driver']}")
    if not any(r["chosen"] for r in rows):
        click.echo("no device would be chosen: " + (errors[0] if errors else "?"), err=True)
