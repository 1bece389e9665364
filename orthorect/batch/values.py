"""The ortho options of a batch job: their defaults and the parser of each value as a manifest
cell (a string) or a JSON value gives it (see docs/batch.md).

Parsing only: the values and their rules are :mod:`orthorect.ortho.options`' (one source for
the command line, the manifest and the library), so that a bad value reads the same in a
manifest cell (``jobs.csv row 3, key 'res': expected a number > 0, got 0``) as on the command
line (``--res 0: expected a number > 0``): one message, made once (``option_error``).
"""

from __future__ import annotations

from ..ortho.options import check_value, defaults_by_name, parse_bool, parse_value

#: the manifest's ortho columns, in the order the messages list them (``occlusion-mask`` and
#: ``max-output-mpx`` are ortho's only); --tr X Y is res and res-y (res-y only when the pixels
#: are not square), --te is bounds with tap false: no columns of their own; --threads is the
#: process's (PoCL reads it once per process), not a job's
_KEYS = ("crs", "res", "res-y", "bounds", "resampling", "mode", "tolerance", "nodata", "co",
         "cog", "tile", "dem-resampling", "device", "dem-fill", "dtype", "tap", "dst-alpha")

_D = defaults_by_name()
#: the ortho defaults by their command-line names (from OrthoOptions: one source of truth)
ORTHO_DEFAULTS: dict = {
    **{k: _D[k] for k in _KEYS},
    "stac": False,  # a STAC Item beside the output (not an OrthoOptions field: a product)
    "occlusion": _D["occlusion"],  # true ortho (docs/true-ortho.md); a mask file is ortho's only
}


def _parser(key: str):
    def parse(v: object) -> object:
        """The cell parsed, then held to the option's rule (raises OptionError, a ValueError
        whose ``detail`` is the message as a manifest cell's error gives it)."""
        return check_value(key, parse_value(key, v))

    parse.__name__ = f"parse_{key.replace('-', '_')}"
    return parse


OPTION_PARSERS = {key: _parser(key) for key in ORTHO_DEFAULTS}
OPTION_PARSERS["stac"] = lambda v: parse_bool(v, "stac")
"""Each ortho option by its command-line name: value -> parsed value; ValueError (an
OptionError) names what was expected."""
