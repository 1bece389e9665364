"""Mutation score of the packages that carry the geometry (``make mutation``; not in ``make test``).

For each package below, in a scratch copy of the work tree (the repository is left untouched:
mutmut writes its ``mutants/`` folder beside the code it mutates), mutmut 3 is configured with
the package as ``only_mutate`` and a FAST test selection of its own (the full suite is ~3 min:
far too slow per mutant), then a seeded random sample of the package's mutants is run (mutmut
runs, per mutant, only the selected tests that reach the mutated function, with ``-x``). The
result per mutant (killed, survived, no tests, timeout) goes to ``--out`` (JSON) and a table per
package is printed (the one in ``docs/mutation.md``). A surviving mutant is shown with
``--show``: its diff, to be killed by a new test or explained as equivalent.

Usage::

    python bench/mutation.py                       # every package, 40 mutants each
    python bench/mutation.py --packages rpc --sample 0   # every mutant of rpc (slow)
    python bench/mutation.py --show                # also print the surviving mutants' diffs

Costs (2 cores, ``nice -n 19``): generating the mutants and mutmut's one traced run of the
selection take 20-60 s a package; a mutant 1-40 s (killed ones stop at the first failing test).
"""

from __future__ import annotations

import argparse
import json
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: package -> (files mutated (mutmut globs), the fast pytest selection that must kill them)
PACKAGES: dict[str, tuple[list[str], list[str]]] = {
    "model": (["orthorect/model/*"], [
        "tests/test_equations.py", "tests/test_model.py", "tests/test_compose.py",
        "tests/test_oracle.py", "tests/test_geomodel.py", "tests/test_survivors.py",
        "-k", "not experiment_tables and not self_check"]),
    "engine": (["orthorect/engine/*"], [
        "tests/test_kernels.py", "tests/test_resample.py", "tests/test_rpc_terms.py",
        "tests/test_ray.py", "tests/test_ortho.py", "tests/test_survivors.py",
        "tests/test_occlusion.py", "-k", "not coordinate_image and not texture and not "
        "geoid_converts and not every_resampling"]),
    "rpc": (["orthorect/rpc/*"], [
        "tests/test_rpc_terms.py", "tests/test_rpc.py", "tests/test_rpc_read.py",
        "tests/test_compose.py", "tests/test_geomodel.py", "tests/test_survivors.py",
        "tests/test_vs_gdal.py", "-k", "not jitter and not 10k_scene and not real_pleiades "
        "and not los_ and not qde"]),
    "refine": (["orthorect/refine/*"], [
        "tests/test_compose.py", "tests/test_refine.py", "tests/test_qde.py",
        "-k", "not experiment_tables"]),
    "grid": (["orthorect/ortho/tiles.py", "orthorect/ortho/plan.py"], [
        "tests/test_ortho.py", "tests/test_plan.py", "-k",
        "reported or kernels_against or bad_inputs or test_plan"]),
}
#: "suspicious" (the tests errored rather than failed) and "timeout" mutants were detected
DETECTED = ("killed", "timeout", "suspicious")
#: a mutant of a first run that a recheck no longer makes (its code changed): not counted
GONE = "not made any more"


def scratch_copy(dst: Path) -> None:
    """The work tree's files (tracked and new, not ignored) in ``dst``; the OpenCL sources also
    as ``orthorect/kernels`` (the wheel's layout) so that the copy imports nothing from here."""
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                         capture_output=True, check=True).stdout.decode()
    for name in filter(None, out.split("\0")):
        src = ROOT / name
        if src.is_file():
            (dst / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / name)
    shutil.copytree(dst / "kernels", dst / "orthorect" / "kernels", dirs_exist_ok=True)


def configure(dst: Path, only: list[str], selection: list[str]) -> None:
    """Replace the copy's ``[tool.mutmut]`` section by this package's (test files that this
    checkout does not have are left out)."""
    selection = [a for a in selection if not a.startswith("tests/") or (dst / a).exists()]
    text = (dst / "pyproject.toml").read_text()
    text = re.sub(r"(?ms)^\[tool\.mutmut\]\n.*?(?=^\[|\Z)", "", text)
    text += ("\n[tool.mutmut]\n"
             'source_paths = ["orthorect/"]\n'
             f"only_mutate = {json.dumps(only)}\n"
             f"pytest_add_cli_args_test_selection = {json.dumps(selection)}\n"
             'pytest_add_cli_args = ["-p", "no:cacheprovider", "-W", "ignore"]\n'
             'process_isolation = "forkserver"\n')
    (dst / "pyproject.toml").write_text(text)


def mutmut(dst: Path, *args: str, timeout: float | None = None) -> str:
    exe = Path(sys.executable).with_name("mutmut")
    r = subprocess.run(["nice", "-n", "19", str(exe), *args], cwd=dst, capture_output=True,
                       text=True, timeout=timeout)
    return r.stdout + r.stderr


def results(dst: Path) -> dict[str, str]:
    """mutant name -> status, from ``mutmut results --all true``."""
    out = mutmut(dst, "results", "--all", "true")
    return dict(re.findall(r"^\s+(\S+__mutmut_\d+): (.+?)\s*$", out, flags=re.M))


def run_package(name: str, sample: int, seed: int, children: int, show: bool,
                names_only: list[str] | None = None) -> dict:
    """One package: its mutants generated, ``sample`` of them (or ``names_only``) run."""
    only, selection = PACKAGES[name]
    with tempfile.TemporaryDirectory(prefix=f"mutation-{name}-") as tmp:
        dst = Path(tmp)
        scratch_copy(dst)
        configure(dst, only, selection)
        t0 = time.perf_counter()
        # generate the mutants and trace the selection once (no mutant matches the name)
        log = mutmut(dst, "run", "--max-children", str(children), "no-such-mutant")
        names = sorted(results(dst))
        if not names:
            raise SystemExit(f"{name}: mutmut made no mutants:\n{log[-3000:]}")
        missing: list[str] = []
        if names_only is not None:
            missing = sorted(set(names_only) - set(names))
            if missing:  # the code changed since: those mutants are not made any more
                print(f"{name}: {len(missing)} mutants not made any more: {missing[:3]}")
            picked = sorted(set(names_only) & set(names))
        else:
            picked = (sorted(random.Random(seed).sample(names, sample))
                      if 0 < sample < len(names) else names)
        if picked:  # (no names would run every mutant)
            mutmut(dst, "run", "--max-children", str(children), *picked)
        status = results(dst)
        got = {n: status.get(n, "not checked") for n in picked}
        got.update({n: GONE for n in missing})
        shown = {n: mutmut(dst, "show", n) for n, s in got.items()
                 if s not in DETECTED and s != GONE} if show else {}
    counts: dict[str, int] = {}
    for s in got.values():
        counts[s] = counts.get(s, 0) + 1
    killed = sum(counts.get(k, 0) for k in DETECTED)
    return {"package": name, "files": only, "selection": selection, "mutants": len(names),
            "sampled": len(picked), "seed": seed, "counts": counts,
            "score": killed / max(1, len(picked)), "seconds": time.perf_counter() - t0,
            "status": got, "diffs": shown}


def table(reps: list[dict]) -> str:
    rows = ["| package | mutants | sampled | killed | timeout / suspicious | survived | "
            "no tests | score |", "|---|---|---|---|---|---|---|---|"]
    for r in reps:
        c = r["counts"]
        rows.append(f"| {r['package']} | {r['mutants']} | {r['sampled']} | "
                    f"{c.get('killed', 0)} | {c.get('timeout', 0) + c.get('suspicious', 0)} | "
                    f"{c.get('survived', 0)} | {c.get('no tests', 0)} | "
                    f"{100 * r['score']:.0f} % |")
    return "\n".join(rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--packages", default=",".join(PACKAGES))
    ap.add_argument("--sample", type=int, default=40, help="mutants per package (0: all)")
    ap.add_argument("--seed", type=int, default=16)
    ap.add_argument("--children", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("mutation-results.json"))
    ap.add_argument("--show", action="store_true", help="print the survivors' diffs")
    ap.add_argument("--recheck", type=Path, help="a previous --out: run again only its "
                    "mutants that were not detected (after new tests), the others kept")
    a = ap.parse_args()
    reps = []
    before = {r["package"]: r for r in json.loads(a.recheck.read_text())} if a.recheck else {}
    for name in a.packages.split(","):
        if name not in PACKAGES:
            ap.error(f"unknown package {name!r} (one of {', '.join(PACKAGES)})")
        if a.recheck and name not in before:
            continue
        if a.recheck:
            old = before[name]
            todo = [n for n, s in old["status"].items() if s not in DETECTED]
            rep = run_package(name, 0, a.seed, a.children, a.show, names_only=todo)
            status = dict(old["status"], **rep["status"])
            counts: dict[str, int] = {}
            for s in status.values():
                counts[s] = counts.get(s, 0) + 1
            counted = len(status) - counts.get(GONE, 0)
            rep.update(status=status, counts=counts, sampled=counted, mutants=old["mutants"],
                       score=sum(counts.get(k, 0) for k in DETECTED) / max(1, counted),
                       rechecked=len(todo), first_counts=old["counts"])
        else:
            rep = run_package(name, a.sample, a.seed, a.children, a.show)
        reps.append(rep)
        print(f"{name}: {rep['counts']} score {100 * rep['score']:.0f} % "
              f"({rep['seconds']:.0f} s)", flush=True)
        for n, d in rep["diffs"].items():
            print(f"--- {rep['status'][n]}: {n}\n{d}")
        a.out.write_text(json.dumps(reps, indent=1))
    print(table(reps))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
