"""Fuzzing campaign of orthorect's readers (issue 14): mutated inputs, each of which must end in a
valid model or in an :class:`~orthorect.errors.OrthorectError` -- never another exception (a
crash), a hang, or a model that breaks what its format promises (garbage accepted).

    python bench/fuzz.py                        # 2000 inputs per reader, then the table
    python bench/fuzz.py -n 5000 --reader scene --reader zy3
    python bench/fuzz.py --reader gcp-csv --seed 123 --show    # one input, its traceback

Seeds are made by the simulator (so every reader except the vendor ones runs without test
data) plus the shared sample files where ``../shared/data`` is there. Each input is one seeded
draw of 1-3 mutators (byte flips, truncation, NaN/inf/huge/empty numbers, numbers scaled,
deleted/duplicated/swapped lines, wrong encodings, junk, JSON leaves replaced or deleted,
``.npy`` headers declaring huge arrays, XML entity attacks, files removed from or added to a
product folder): ``(reader, seed)`` always gives the same input.

The inputs run in a worker process (``--worker``) under a memory limit (a huge allocation is a
MemoryError, i.e. a crash, not the machine's end) with a per-input time limit: SIGALRM inside
the worker (the site of a Python-level hang is reported) and a hard deadline in the parent that
kills and restarts the worker (a hang in C). ``tests/test_fuzz.py`` runs a bounded campaign of
the same mutators in the suite.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import random
import re
import select
import shutil
import signal
import subprocess
import sys
import time
import traceback
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from fuzz_targets import Target, data_dir, make_targets, prepare

HERE = Path(__file__).resolve()
OUTCOMES = ("valid", "error", "crash", "hang", "garbage")

# ------------------------------------------------------------------------------------------------
# mutators: (rng, data) -> (data, description)
# ------------------------------------------------------------------------------------------------

_NUMBER = re.compile(rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
SPECIALS = [b"NaN", b"nan", b"inf", b"-inf", b"Infinity", b"-Infinity", b"1e308", b"-1e308",
            b"1e999", b"-1e400", b"0", b"-0", b"", b" ", b"1e9", b"1e10", b"-1", b"1e20",
            b"99999999999999999999999", b"4.9e-324", b"0x10", b"1_000", b"1,5", b"--1", b".",
            b"e5", b"1e", b"\xd9\xa1\xd9\xa2", b"true", b"null", b"\"1\"", b"1e-320"]
SCALES = [1e6, 1e-6, -1.0, 1e12, 1e-12, 3.2e7, 0.0, 1e300]
OFFSETS = [1e9, -1e9, 2 * 86400.0, 3600.0, 1e-9, -1e-3, 0.5, 1e7]
JUNK = [b'"', b"{", b"}", b"[", b"]", b",", b":", b";", b"=", b"<", b">", b"&", b"\n", b"\x00",
        b"\xc3\xa9", b"\xff", b"\\", b"'", b"\t", b"#", b"//", b"<!--", b"]]>", b"\r",
        b'"""']


def _lines(data: bytes) -> list[bytes]:
    return data.splitlines(keepends=True) or [b""]


def m_flip(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    if not data:
        return b"\x00", "flip (empty)"
    b = bytearray(data)
    where = [rng.randrange(len(b)) for _ in range(rng.randint(1, 4))]
    for i in where:
        b[i] ^= 1 << rng.randrange(8)
    return bytes(b), f"flip @{where}"


def m_truncate(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    n = rng.randrange(len(data)) if data else 0
    return data[:n], f"truncate @{n}"


def m_empty(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    return rng.choice([b"", b"\n", b" \n\n", b"\xef\xbb\xbf"]), "empty"


def _number_spans(data: bytes) -> list[tuple[int, int]]:
    return [m.span() for m in _NUMBER.finditer(data)]


def m_number(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    spans = _number_spans(data)
    if not spans:
        return m_flip(rng, data)
    a, b = rng.choice(spans)
    new = rng.choice(SPECIALS)
    return data[:a] + new + data[b:], f"number @{a} {data[a:b]!r} -> {new!r}"


def m_scale(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    spans = _number_spans(data)
    if not spans:
        return m_flip(rng, data)
    a, b = rng.choice(spans)
    try:
        v = float(data[a:b]) * rng.choice(SCALES)
    except ValueError:
        return m_number(rng, data)
    new = repr(v).encode()
    return data[:a] + new + data[b:], f"scale @{a} {data[a:b]!r} -> {new!r}"


_SIZE_FIELD = re.compile(rb"(NCOLS|NROWS|number_lines|number_samples|number_of_[a-z_]+|"
                         rb"groupNumber|\"lines\"|\"samples\"|LINE_SCALE|SAMP_SCALE|"
                         rb"lineScale|sampScale)[^0-9\n]{1,6}([0-9][0-9.]*)")


def m_size(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    """A size or count field (NCOLS, number_samples, "lines" ...) made huge, zero or negative."""
    hits = list(_SIZE_FIELD.finditer(data))
    if not hits:
        return m_number(rng, data)
    m = rng.choice(hits)
    a, b = m.span(2)
    new = rng.choice([b"1000000000", b"10000000000", b"99999999999999999999", b"0", b"-5",
                      b"1", b"2000000", b"4294967297"])
    return data[:a] + new + data[b:], f"size {m.group(1)!r} {data[a:b]!r} -> {new!r}"


def m_delete_line(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    ls = _lines(data)
    i = rng.randrange(len(ls))
    return b"".join(ls[:i] + ls[i + 1:]), f"delete line {i + 1}"


def m_duplicate_line(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    ls = _lines(data)
    i = rng.randrange(len(ls))
    k = rng.choice([1, 1, 2, 50])
    return b"".join(ls[:i] + [ls[i]] * (k + 1) + ls[i + 1:]), f"duplicate line {i + 1} x{k}"


def m_swap_lines(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    ls = _lines(data)
    i, j = rng.randrange(len(ls)), rng.randrange(len(ls))
    ls[i], ls[j] = ls[j], ls[i]
    return b"".join(ls), f"swap lines {i + 1} {j + 1}"


def m_repeat_block(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    ls = _lines(data)
    i = rng.randrange(len(ls))
    j = min(len(ls), i + rng.randint(2, 12))
    return b"".join(ls[:j] + ls[i:j] + ls[j:]), f"repeat lines {i + 1}-{j}"


def m_junk(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    i = rng.randrange(len(data) + 1)
    junk = b"".join(rng.choice(JUNK) for _ in range(rng.randint(1, 3)))
    return data[:i] + junk + data[i:], f"junk @{i} {junk!r}"


def m_run(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    """A long run of one character (blanks, a letter, digits ...): where a parser's regular
    expression backtracks, a run of a few thousand takes minutes."""
    i = rng.randrange(len(data) + 1)
    ch = rng.choice([b" ", b"\t", b"a", b"0", b".", b"=", b"-", b";", b'"', b"\n"])
    n = rng.choice([300, 3000, 30000])
    return data[:i] + ch * n + data[i:], f"run @{i} {ch!r} x{n}"


def m_encoding(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    kind = rng.choice(["utf16", "utf16be", "latin1", "bom", "invalid", "nul", "crlf", "cr"])
    text = data.decode("utf-8", errors="replace")
    if kind == "utf16":
        return text.encode("utf-16"), kind
    if kind == "utf16be":
        return text.encode("utf-16-be"), kind
    if kind == "latin1":
        i = rng.randrange(len(text) + 1)
        return (text[:i] + "é°" + text[i:]).encode("latin-1", errors="replace"), kind
    if kind == "bom":
        return b"\xef\xbb\xbf" + data, kind
    i = rng.randrange(len(data) + 1)
    if kind == "invalid":
        return data[:i] + b"\xff\xfe\xc3(" + data[i:], kind
    if kind == "nul":
        return data[:i] + b"\x00" + data[i:], kind
    if kind == "crlf":
        return data.replace(b"\n", b"\r\n"), kind
    return data.replace(b"\n", b"\r"), kind


# -- JSON documents: a leaf replaced, a key deleted, an array shortened or grown ---------------

JSON_VALUES: list[object] = [math.nan, math.inf, -math.inf, 1e308, -1e308, 10 ** 400, 0, -1,
                             0.5, 10 ** 12, 10 ** 9, 2 ** 63, True, None, "", "abc", [], {},
                             [1, 2], [[1, 2, 3]], "@fixture-fifo.npy", "@huge.npy", "@missing.npy",
                             "@/dev/zero", "@.", "@", "@../seed.json", "1e3",
                             "1980-01-01T00:00:00Z", "9999-99-99T99:99:99Z"]


ARRAY_REFS = ["@fixture-fifo.npy", "@huge.npy", "@/dev/zero", "@missing.npy", "@.", "@",
              "@psi_x.npy", "@q.npy", "@truth.json", "@/proc/self/status"]


def _json_paths(doc: object, path: tuple = ()) -> list[tuple]:
    out = [path]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _json_paths(v, path + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:6] + doc[-2:] if len(doc) > 8 else doc):
            j = i if i < 6 or len(doc) <= 8 else len(doc) - 8 + i
            out += _json_paths(v, path + (j,))
    return out


def _at(doc: object, path: tuple) -> object:
    for k in path:
        doc = doc[k]
    return doc


def m_json(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    try:
        doc = json.loads(data)
    except (ValueError, UnicodeDecodeError, RecursionError):
        return m_number(rng, data)
    paths = [p for p in _json_paths(doc) if p]
    if not paths:
        return m_junk(rng, data)
    path = rng.choice(paths)
    parent = _at(doc, path[:-1])
    key = path[-1]
    op = rng.choice(["replace", "replace", "replace", "perturb", "perturb", "perturb",
                     "delete", "shorten", "grow", "nest", "times", "swap", "deep", "ref"])
    if op == "ref":  # a whole array replaced by an array file reference
        arrays = [p for p in paths if isinstance(_at(doc, p), list)]
        path = rng.choice(arrays) if arrays else path
        parent, key = _at(doc, path[:-1]), path[-1]
    val = parent[key]
    if op == "perturb" and isinstance(val, int | float) and not isinstance(val, bool):
        parent[key] = rng.choice([val * rng.choice(SCALES), val + rng.choice(OFFSETS), -val,
                                  int(val) if isinstance(val, float) and math.isfinite(val)
                                  else float(val)])
    elif op == "swap" and isinstance(val, list) and len(val) > 1:
        i, j = rng.randrange(len(val)), rng.randrange(len(val))
        val[i], val[j] = val[j], val[i]
    elif op == "deep":
        parent[key] = "__DEEP__"
    elif op == "ref":
        parent[key] = rng.choice(ARRAY_REFS)
    elif op == "delete":
        del parent[key]
    elif op == "shorten" and isinstance(val, list) and val:
        del val[rng.randrange(len(val)):]
    elif op == "grow" and isinstance(val, list) and val:
        val.extend(val[-1:] * rng.choice([1, 3, 100]))
    elif op == "nest":
        parent[key] = [val]
    elif op == "times" and isinstance(val, list) and len(val) > 2 and all(
            isinstance(x, int | float) for x in val):
        i = rng.randrange(len(val))
        val[i] = rng.choice([val[i] + 1e9, val[0], val[i] - 1e-7, -val[i], val[i] * 1e6])
    else:
        op = "replace"
        parent[key] = rng.choice(JSON_VALUES)
    where = "/".join(str(k) for k in path)
    shown = json.dumps(parent.get(key) if isinstance(parent, dict) else
                       (parent[key] if isinstance(key, int) and key < len(parent) else None),
                       default=repr)[:40]
    text = json.dumps(doc, allow_nan=True)
    if op == "deep":  # nesting deeper than any parser's recursion
        n = rng.choice([2000, 100000])
        text = text.replace('"__DEEP__"', "[" * n + "]" * n)
        shown = f"{n} nested lists"
    return text.encode(), f"json {op} {where} -> {shown}"


# -- .npy arrays: a header declaring another shape or type -------------------------------------

def m_npy_header(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    shape = rng.choice(["(1000000000,)", "(10000000000, 4)", "(4611686018427387904,)",
                        "(0,)", "(3, 0)", "(-1,)", "(2, 2, 2)", "()", "(100,)"])
    descr = rng.choice(["<f8", "<f8", "<f4", "<i8", "|b1", "<U10", "|O", "<c16", ">f8"])
    header = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}"
    header = header + " " * (-(len(header) + 11) % 64) + "\n"
    raw = b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header.encode()
    body = data[128:] if len(data) > 128 else data
    return raw + body, f"npy header {descr} {shape}"


# -- XML: entity attacks, deep nesting ---------------------------------------------------------

XML_ATTACKS = {
    "billion-laughs": b'<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">'
                      b'<!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">'
                      b'<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>\n',
    "external-entity": b'<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY xxe SYSTEM '
                       b'"file:///etc/passwd">]>\n',
    "external-dtd": b'<?xml version="1.0"?>\n<!DOCTYPE x SYSTEM "http://127.0.0.1:9/x.dtd">\n',
    "parameter-entity": b'<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY % p SYSTEM '
                        b'"file:///etc/passwd"> %p;]>\n',
}


def m_xml(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    kind = rng.choice([*XML_ATTACKS, "nesting", "entity-ref", "cdata"])
    body = re.sub(rb"^\s*<\?xml[^>]*\?>", b"", data)
    if kind in XML_ATTACKS:
        ref = b"&lol3;" if kind == "billion-laughs" else b"&xxe;"
        out = XML_ATTACKS[kind] + body
        spans = _number_spans(out[len(XML_ATTACKS[kind]):])
        if spans and kind in ("billion-laughs", "external-entity"):
            a, b = rng.choice(spans)
            a += len(XML_ATTACKS[kind])
            b += len(XML_ATTACKS[kind])
            out = out[:a] + ref + out[b:]
        return out, f"xml {kind}"
    close = body.rfind(b"</")
    if close < 0:
        return m_junk(rng, data)
    if kind == "nesting":
        n = rng.choice([1000, 100000])
        return body[:close] + b"<a>" * n + b"</a>" * n + body[close:], f"xml nesting {n}"
    if kind == "entity-ref":
        return body[:close] + b"&undefined;" + body[close:], "xml undefined entity"
    return body[:close] + b"<![CDATA[1e999]]>" + body[close:], "xml cdata"


TEXT_MUTATORS: list[Callable] = [m_flip, m_truncate, m_empty, m_number, m_number, m_number,
                                 m_scale, m_scale, m_size, m_delete_line, m_delete_line,
                                 m_duplicate_line, m_swap_lines, m_repeat_block, m_junk,
                                 m_run, m_encoding]
MUTATORS: dict[str, list[Callable]] = {
    "text": TEXT_MUTATORS,
    "json": TEXT_MUTATORS + [m_json] * 10,
    "xml": TEXT_MUTATORS + [m_xml] * 3,
    "npy": [m_flip, m_truncate, m_empty, m_npy_header, m_npy_header, m_npy_header],
    "binary": [m_flip, m_flip, m_flip, m_truncate, m_empty],
}


def file_kind(name: str) -> str:
    low = name.lower()
    if low.endswith(".json"):
        return "json"
    if low.endswith((".xml", ".dim", ".vrt")):
        return "xml"
    if low.endswith(".npy"):
        return "npy"
    if low.endswith((".tif", ".tiff")):
        return "binary"
    return "text"


# ------------------------------------------------------------------------------------------------
# targets: the readers, their seed files and what a loaded model must satisfy
# ------------------------------------------------------------------------------------------------



# ------------------------------------------------------------------------------------------------
# one input
# ------------------------------------------------------------------------------------------------


class InputTimeout(BaseException):
    """The per-input time limit (a BaseException: no reader's ``except Exception`` eats it)."""


def _on_alarm(signum, frame):  # noqa: ARG001 - a signal handler's signature
    raise InputTimeout()


def site_of(exc: BaseException) -> str:
    """``orthorect/gcps.py:123 read_gcps``: the innermost frame in orthorect (else the last)."""
    import orthorect

    pkg = Path(orthorect.__file__).resolve().parent
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.name != "_on_alarm"]
    ours = [f for f in frames if f.filename.startswith(str(pkg))]
    f = (ours or frames or [None])[-1]
    if f is None:
        return "?"
    name = os.path.relpath(f.filename, pkg.parent) if ours else Path(f.filename).name
    return f"{name}:{f.lineno} {f.name}"


def mutate(target: Target, seed: int) -> tuple[str, str, bytes | None, list[str]]:
    """The input ``seed`` of ``target``: (file, entry, new bytes or None, description);
    folder mutations return their file operations in the description's tail."""
    rng = random.Random(f"{target.name}/{seed}")
    name, entry = rng.choice(target.inputs)
    if target.folder_mutations and rng.random() < 0.08:
        op = rng.choice(["remove", "extra", "image"])
        return name, entry, None, [f"folder {op} {name}"]
    data = (target.folder / name).read_bytes()
    desc = []
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        data, d = rng.choice(MUTATORS[file_kind(name)])(rng, data)
        desc.append(d)
    return name, entry, data, desc


def _folder_op(scratch: Path, name: str, op: str) -> None:
    if op == "remove":
        (scratch / name).unlink()
    elif op == "extra":
        stem, dot, ext = name.rpartition(".")
        (scratch / f"COPY_{stem or name}{dot}{ext}").write_bytes((scratch / name).read_bytes())
    else:
        (scratch / "image.tif").write_bytes(b"II*\x00 not really a TIFF")


def _restore(scratch: Path, seed_folder: Path, touched: str) -> None:
    keep = {p.name for p in seed_folder.iterdir()}
    for p in scratch.iterdir():
        if p.name not in keep and not p.name.startswith("fixture-"):
            p.unlink() if not p.is_dir() else shutil.rmtree(p)
    shutil.copy2(seed_folder / touched, scratch / touched)


def run_input(target: Target, scratch: Path, seed: int, timeout: float) -> dict:
    """Mutate, read, check: ``{"outcome", "site", "detail", "mutation", "ms"}``."""
    from orthorect.errors import OrthorectError

    name, entry, data, desc = mutate(target, seed)
    if data is None:
        _folder_op(scratch, name, desc[0].split()[1])
    else:
        (scratch / name).write_bytes(data)
    res = {"seed": seed, "file": name, "mutation": "; ".join(desc), "site": "", "detail": ""}
    t0 = time.perf_counter()
    old = signal.signal(signal.SIGALRM, _on_alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        try:
            model = target.load(scratch / entry, scratch)
            try:
                problems = target.sanity(model)
            except Exception as exc:  # noqa: BLE001 - a model the checks cannot even read
                problems = [f"the checks raised {type(exc).__name__}: {exc}"]
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        res["outcome"] = "garbage" if problems else "valid"
        res["detail"] = "; ".join(problems)[:300]
    except InputTimeout as exc:
        res.update(outcome="hang", site=site_of(exc), detail=f"over {timeout:g} s")
    except OrthorectError as exc:
        res.update(outcome="error", detail=str(exc)[:300])
    except BaseException as exc:  # noqa: BLE001 - every other exception is the finding
        if isinstance(exc, KeyboardInterrupt):
            raise
        res.update(outcome="crash", site=f"{site_of(exc)} {type(exc).__name__}",
                   detail=str(exc)[:300])
    finally:
        signal.signal(signal.SIGALRM, old)
        _restore(scratch, target.folder, name)
    res["ms"] = round((time.perf_counter() - t0) * 1e3, 1)
    return res


# ------------------------------------------------------------------------------------------------
# the worker process and its parent
# ------------------------------------------------------------------------------------------------


def _limit_memory(mb: int) -> None:
    import resource

    with open("/proc/self/status") as fh:
        vm = next((int(ln.split()[1]) for ln in fh if ln.startswith("VmSize:")), 0)
    limit = vm * 1024 + mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def worker(workdir: Path, mem_mb: int) -> None:
    """Answer ``{"target", "seed", "timeout"}`` lines on stdin with result lines on stdout."""
    import warnings

    out = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # anything a reader prints goes to stderr, not into the protocol
    warnings.simplefilter("ignore")
    targets = make_targets(workdir)
    scratch = {}
    for name, t in targets.items():
        scratch[name] = workdir / "scratch" / name
        shutil.rmtree(scratch[name], ignore_errors=True)
        shutil.copytree(t.folder, scratch[name])
        with contextlib.suppress(OSError):
            os.mkfifo(scratch[name] / "fixture-fifo.npy")
    if mem_mb:
        _limit_memory(mem_mb)
    out.write(json.dumps({"ready": sorted(targets)}) + "\n")
    for line in sys.stdin:
        cmd = json.loads(line)
        t = targets[cmd["target"]]
        out.write(json.dumps(run_input(t, scratch[t.name], cmd["seed"], cmd["timeout"])) + "\n")


@dataclass
class Runner:
    """A worker process (restarted after a death or a hard hang) and its line protocol."""

    workdir: Path
    mem_mb: int = 2048
    grace: float = 5.0
    proc: subprocess.Popen | None = None
    buf: bytes = b""
    names: list[str] = field(default_factory=list)

    def start(self) -> None:
        log = open(self.workdir / "worker-stderr.log", "ab")  # noqa: SIM115 - the worker's
        self.proc = subprocess.Popen(
            [sys.executable, str(HERE), "--worker", str(self.workdir), "--mem-mb",
             str(self.mem_mb)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log,
            cwd=self.workdir)
        log.close()
        self.buf = b""
        ready = self._line(120.0)
        if ready is None:
            raise RuntimeError(f"the fuzz worker did not start (see {self.workdir}/"
                               "worker-stderr.log)")
        self.names = json.loads(ready)["ready"]

    def _line(self, timeout: float) -> str | None:
        fd = self.proc.stdout.fileno()
        end = time.monotonic() + timeout
        while b"\n" not in self.buf:
            left = end - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                return None
            chunk = os.read(fd, 65536)
            if not chunk:
                return None
            self.buf += chunk
        line, _, self.buf = self.buf.partition(b"\n")
        return line.decode()

    def run(self, target: str, seed: int, timeout: float) -> dict:
        if self.proc is None or self.proc.poll() is not None:
            self.start()
        self.proc.stdin.write((json.dumps({"target": target, "seed": seed, "timeout": timeout})
                               + "\n").encode())
        self.proc.stdin.flush()
        line = self._line(timeout + self.grace)
        if line is not None:
            return json.loads(line)
        alive = self.proc.poll() is None
        self.close()
        res = {"seed": seed, "file": "", "mutation": "", "ms": None}
        if alive:
            return {**res, "outcome": "hang", "site": "(in C: killed by the parent)",
                    "detail": f"no answer within {timeout + self.grace:g} s"}
        return {**res, "outcome": "crash", "site": f"(worker died: {self.proc.returncode})",
                "detail": "the worker process died"}

    def close(self) -> None:
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()
            self.proc.stdin.close()
            self.proc.stdout.close()


def campaign(runner: Runner, target: str, seeds, timeout: float = 5.0) -> list[dict]:
    """The results of ``target`` on every seed in ``seeds``; a dead or hung worker is restarted
    and its input reported (the mutation is filled in from the seed)."""
    results = []
    for s in seeds:
        r = runner.run(target, s, timeout)
        if not r["mutation"]:
            t = make_targets(runner.workdir)[target]
            name, _, _, desc = mutate(t, s)
            r.update(file=name, mutation="; ".join(desc))
        results.append(r)
    return results


def summary(target: str, results: list[dict]) -> dict:
    n = Counter(r["outcome"] for r in results)
    sites = Counter(r["site"] for r in results if r["outcome"] == "crash")
    return {"reader": target, "inputs": len(results), **{k: n.get(k, 0) for k in OUTCOMES},
            "crash_sites": len(sites), "sites": dict(sites),
            "max_ms": max((r["ms"] or 0 for r in results), default=0)}


def failures(results: list[dict], limit: int = 12) -> str:
    """The crashes, hangs and garbage of ``results``, one line each, with how to rerun one."""
    bad = [r for r in results if r["outcome"] in ("crash", "hang", "garbage")]
    rows = [f"seed {r['seed']} [{r['file']}: {r['mutation']}] {r['outcome']} {r['site']}: "
            f"{r['detail'][:160]}" for r in bad[:limit]]
    more = [f"... and {len(bad) - limit} more"] if len(bad) > limit else []
    return "\n".join(rows + more)


def table(rows: list[dict]) -> str:
    head = "| reader | inputs | valid | clean error | crash (sites) | hang | garbage accepted |"
    out = [head, "|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        out.append(f"| {r['reader']} | {r['inputs']} | {r['valid']} | {r['error']} | "
                   f"{r['crash']} ({r['crash_sites']}) | {r['hang']} | {r['garbage']} |")
    return "\n".join(out)


def show(workdir: Path, target: str, seed: int) -> None:
    """Run one input here, in this process, and print its mutation and any traceback."""
    from orthorect.errors import OrthorectError

    t = make_targets(workdir)[target]
    scratch = workdir / "show" / target
    shutil.rmtree(scratch, ignore_errors=True)
    shutil.copytree(t.folder, scratch)
    name, entry, data, desc = mutate(t, seed)
    if data is None:
        _folder_op(scratch, name, desc[0].split()[1])
    else:
        (scratch / name).write_bytes(data)
    print(f"{target} seed {seed}: {scratch / name}: {'; '.join(desc)}")
    try:
        model = t.load(scratch / entry, scratch)
        print("loaded:", type(model).__name__, "problems:", t.sanity(model))
    except OrthorectError as exc:
        print(f"clean error: {exc}")
    except Exception:  # noqa: BLE001 - show it
        traceback.print_exc()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", type=int, default=2000, help="inputs per reader")
    ap.add_argument("--reader", action="append", help="only these readers (repeatable)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds per input")
    ap.add_argument("--workdir", default=None, help="seed files and scratch (default: a temp)")
    ap.add_argument("--seed", type=int, default=None, help="with --show: the one input")
    ap.add_argument("--show", action="store_true", help="run one input in-process")
    ap.add_argument("--json", default=None, help="also write the results here")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--mem-mb", type=int, default=2048, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        worker(Path(a.worker), a.mem_mb)
        return
    import tempfile

    workdir = Path(a.workdir or tempfile.mkdtemp(prefix="orthorect-fuzz-"))
    names = prepare(workdir, data_dir())
    if a.show:
        show(workdir, a.reader[0], a.seed or 0)
        return
    runner = Runner(workdir)
    rows, every = [], {}
    try:
        for name in a.reader or names:
            t0 = time.perf_counter()
            res = campaign(runner, name, range(a.first_seed, a.first_seed + a.n), a.timeout)
            rows.append(summary(name, res))
            every[name] = res
            print(f"{name}: {len(res)} inputs in {time.perf_counter() - t0:.1f} s",
                  file=sys.stderr)
            if failures(res):
                print(failures(res, 40), file=sys.stderr)
    finally:
        runner.close()
    print(table(rows))
    for r in rows:
        for site, k in sorted(r["sites"].items(), key=lambda x: -x[1]):
            print(f"  {r['reader']}: {k} x {site}")
    if a.json:
        Path(a.json).write_text(json.dumps({"summary": rows, "results": every}, indent=1))


if __name__ == "__main__":
    main()
