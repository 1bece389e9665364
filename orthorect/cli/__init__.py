"""The ``orthorect`` command line: a click group, one module per sub-command; what the commands
share (``--co``, the progress line, the ortho options) is in :mod:`.options`."""

from __future__ import annotations

import click

from ..errors import OrthorectError
from .batch import batch
from .compare import compare
from .import_ import import_
from .info import info
from .locate import locate
from .ortho import ortho
from .refine import refine
from .rpc_fit import rpc_fit
from .simulate import simulate


class _Group(click.Group):
    """Report orthorect's own errors as one line, not a traceback."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except OrthorectError as exc:
            raise click.ClickException(str(exc)) from None


@click.group(cls=_Group)
@click.version_option(package_name="orthorect")
def main() -> None:
    """Orthorectification of pushbroom satellite scenes (rigorous models, OpenCL kernels)."""
    from .._warnings import quiet_warnings

    quiet_warnings()


for _name, _cmd in [("simulate", simulate), ("info", info), ("locate", locate),
                    ("ortho", ortho), ("compare", compare), ("refine", refine),
                    ("rpc-fit", rpc_fit), ("import", import_), ("batch", batch)]:
    main.add_command(_cmd, _name)
