"""The ``orthorect`` command line: a click group, one module per sub-command; what the commands
share (``--co``, the progress line, the ortho options) is in :mod:`.options`."""

from __future__ import annotations

import click

from ..errors import OrthorectError
from .batch import batch
from .bench import bench
from .compare import compare
from .devices import devices, print_version
from .import_ import import_
from .info import info
from .locate import locate
from .options import add_verbosity
from .ortho import ortho
from .refine import refine
from .rpc_fit import rpc_fit
from .simulate import simulate


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP: stops a run as Ctrl-C does (temporaries removed), exit 128 + signal."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _terminate(signum, frame):  # noqa: ARG001 - a signal handler's signature
    raise Terminated(signum)


def _catch_signals() -> dict:
    """SIGTERM and SIGHUP handled as Ctrl-C while a command runs; the previous handlers."""
    import signal

    old = {}
    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is not None:
            try:
                old[sig] = signal.signal(sig, _terminate)
            except ValueError:  # not the main thread (an embedding program): leave them
                pass
    return old


_STOPPED: list[int] = []  # the exit status of a run stopped by a signal, once cleaned up
_PROGRAM = False  # True when this process is the ``orthorect`` program (:func:`entry`)


def entry() -> None:
    """The ``orthorect`` program (console script and ``python -m orthorect.cli``).

    A run stopped by Ctrl-C, SIGTERM or SIGHUP has removed its temporaries and said so when
    :meth:`_Group.invoke` returns; the process then ends with ``os._exit``: the interpreter's
    teardown after an interrupted run could meet GDAL's global mutexes still held by a worker
    thread the interruption left behind (seen: "CPLDestroyMutex: Error = 16", SIGSEGV instead
    of exit 130) and pyopencl's finalisers printing noise. Nothing is left to do at that point.
    """
    import os
    import sys

    global _PROGRAM
    _PROGRAM = True
    try:
        main(prog_name="orthorect")
    except SystemExit:
        if _STOPPED:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(_STOPPED[-1])
        raise


class _Group(click.Group):
    """Report orthorect's own errors as one line, not a traceback: exit status 2 for a usage
    error (an unusable output path ...), 1 for failed work, 130 on Ctrl-C, 128 + N on signal
    N (SIGTERM, SIGHUP)."""

    def invoke(self, ctx: click.Context):
        import signal

        old = _catch_signals()
        try:
            return super().invoke(ctx)
        except OrthorectError as exc:
            err = click.ClickException(str(exc))
            err.exit_code = getattr(exc, "exit_code", 1)
            raise err from None
        except KeyboardInterrupt as exc:
            code = 128 + exc.signum if isinstance(exc, Terminated) else 130
            # objects the interruption left half-built (pyopencl's kernel cache caught in its
            # __init__) fail in their finalisers when collected: noise, the process is ending
            if _PROGRAM:  # (not in a caller's process: CliRunner, an embedding program)
                import sys

                sys.unraisablehook = lambda unraisable: None
            click.echo("orthorect: interrupted, nothing half-written was left", err=True)
            _STOPPED.append(code)
            raise click.exceptions.Exit(code) from None
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--version", is_flag=True, expose_value=False, is_eager=True,
              callback=print_version,
              help="Show the versions of orthorect, GDAL, PROJ, pyopencl and OpenCL, and exit.")
def main() -> None:
    """Orthorectification of pushbroom satellite scenes (rigorous models, OpenCL kernels)."""
    from .._warnings import quiet_warnings

    quiet_warnings()


for _name, _cmd in [("simulate", simulate), ("info", info), ("locate", locate),
                    ("ortho", ortho), ("compare", compare), ("refine", refine),
                    ("rpc-fit", rpc_fit), ("import", import_), ("batch", batch),
                    ("devices", devices), ("bench", bench)]:
    main.add_command(add_verbosity(_cmd), _name)
add_verbosity(main)  # orthorect -v CMD as CMD -v
