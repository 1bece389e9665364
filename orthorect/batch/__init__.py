"""Batch production: many scenes, in-process, on a local Dask cluster or on an existing one.

The manifest and glob forms, execution, ``--resume``, the report and the measurements behind
the defaults are described in ``docs/batch.md``; the command is :mod:`orthorect.cli.batch`.
"""

from __future__ import annotations

from .cluster import ClusterError, run_on_cluster, worker_env
from .job import KNOWN_KEYS, PATH_KEYS, Job, ManifestError, build_job
from .manifest import glob_jobs, pattern_fields, read_manifest
from .progress import TILE_TOPIC, Line, Progress
from .report import markdown, summarise, write_report
from .results import error_text, skipped_result
from .run import run_job
from .runner import run_batch, run_jobs
from .sidecar import (
    SIDECAR_FORMAT,
    SIDECAR_SUFFIX,
    check_complete,
    fingerprint,
    sha256_file,
    sidecar_path,
)
from .split import Stopped, forget_task, plan_task, run_split_job, tiles_task
from .values import OPTION_PARSERS, ORTHO_DEFAULTS

__all__ = [
    "KNOWN_KEYS", "OPTION_PARSERS", "ORTHO_DEFAULTS", "PATH_KEYS", "SIDECAR_FORMAT",
    "SIDECAR_SUFFIX", "TILE_TOPIC", "ClusterError", "Job", "Line", "ManifestError", "Progress",
    "Stopped", "build_job", "check_complete", "error_text", "fingerprint", "forget_task",
    "glob_jobs", "markdown", "pattern_fields", "plan_task", "read_manifest", "run_batch",
    "run_job", "run_jobs", "run_on_cluster", "run_split_job", "sha256_file", "sidecar_path",
    "skipped_result", "summarise", "tiles_task", "worker_env", "write_report",
]
