"""Seeded mutation fuzzing of every input format rotflow reads, through the command line.

Each case takes a pristine corresponding pair of one format (``safety.make_samples``: written by
pyvista, meshio, nibabel, numpy or by hand; the s-rep and m3d samples from tests/data), damages the
first file (truncation, byte and bit flips, header numbers scaled by 1e6, negated, made huge or NaN,
lines deleted, duplicated or swapped, bytes inserted or zeroed; inside the .npz members and the
gzip stream too) and runs ``rotflow compare A B --json`` (every fourth case ``interpolate A B -o``
an .npz or a folder). Each run must end in one of two ways:

* accepted: exit 0, stderr silent, stdout standard JSON with both methods' metrics (or an output
  that loads, with finite positions);
* refused: exit 2, one line ``rotflow: error: ...`` naming one of the inputs, stdout empty;

and always: no hang (20 s), no signal, at most 1 GB resident, no temporaries left, inputs unchanged.

About 60 cases run by default; ``-m fuzz`` selects the long run (19 formats x 100 = 1900 cases).
The seed is FUZZ_SEED (environment; default below) and is printed with the counts.
"""

from __future__ import annotations

import collections
import gzip
import io
import os
import random
import re
import shutil
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest

from safety import (ZygotePool, assert_clean, leftovers, make_samples, sha256, strict_json)

# The module fixture runs every case of the session at once: keep them on one xdist worker
# (``--dist loadgroup``), or each worker would run all of them.
pytestmark = pytest.mark.xdist_group("fuzz")

FUZZ_SEED = int(os.environ.get("FUZZ_SEED", "20240611"))
FORMATS = ("vtk", "vtk-binary", "vtp", "vtp-ascii", "ply", "ply-binary", "obj", "off", "stl", "stl-ascii", "gii", "gii.gz",
           "csv", "txt", "npy", "npz", "srep-xml", "srep-json", "m3d")
MUTATORS = ("truncate", "flip", "bits", "number", "count", "delete-line", "duplicate-line", "swap-lines", "insert", "zero",
            "repeat")
LONG_PER_FORMAT = 100
DEFAULT_PER_FORMAT = 3


# -- mutations (pure functions of bytes and a seeded random generator) -----------------------------

NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
#: Where the formats keep their counts (sizes a reader allocates by): VTK legacy and XML, PLY, OFF,
#: GIfTI, .npy headers, s-rep headers, m3d and .srep.json.
COUNT = re.compile(rb'(?:NumberOf\w+="|POINTS |POLYGONS |LINES |VERTICES |CELLS |OFFSETS |CONNECTIVITY |POINT_DATA |FIELD \w+ |'
                   rb'element \w+ |Dim\d="|num\w+ = |"CrestPoints": |"Steps": |\'shape\': \(|, |<nRows>|<nCols>|^OFF\s+|'
                   rb'NumberOfComponents="|offset="|^(?=\d+ \d+ \d+[ \t]*\r?$))(\d+)', re.MULTILINE)
COUNT_EDITS = (lambda x: x * 1000000, lambda x: x * 1000, lambda x: x + 1, lambda x: x - 1, lambda x: 0, lambda x: -x,
               lambda x: 2**31, lambda x: 2**32 + 3, lambda x: 2**63, lambda x: 2**64 + 1)
INSERTS = (b"nan", b"-1", b"1e309", b"\x00", b"<", b">", b"{", b"]", b"\n", b"99999999999999999999", b"\xff\xfe", b"&lol;", b'"')


def _replacement(tok: bytes, rnd: random.Random) -> bytes:
    try:
        x = float(tok)
    except ValueError:
        x = 1.0
    choices = [repr(x * 1e6), repr(-x), "0", "2147483648", "4294967296", "9223372036854775808", "1e308", "nan", "inf", "-1",
               repr(x + 0.5), "", str(int(abs(x)) * 1000003) if abs(x) < 1e15 else "1e20"]
    return rnd.choice(choices).encode()


def mutate(data: bytes, how: str, rnd: random.Random) -> tuple[bytes, str]:
    """``data`` damaged by the mutator ``how``; returns the bytes and what was done (for the report)."""
    n = len(data)
    if how == "truncate":
        f = rnd.choice((0.0, 0.02, 0.1, 0.25, 0.5, 0.75, 0.9, 0.98, 0.999))
        return data[: int(n * f)], f"kept the first {f:g} ({int(n * f)} of {n} bytes)"
    if n == 0:
        return data, "empty"
    b = bytearray(data)
    if how == "flip":
        k = rnd.choice((1, 2, 5, 20, 100))
        for _ in range(k):
            b[rnd.randrange(n)] = rnd.randrange(256)
        return bytes(b), f"{k} random bytes"
    if how == "bits":
        k = rnd.choice((1, 4, 16))
        for _ in range(k):
            i = rnd.randrange(n)
            b[i] ^= 1 << rnd.randrange(8)
        return bytes(b), f"{k} flipped bits"
    if how == "number":
        toks = list(NUMBER.finditer(data))
        if not toks:
            return mutate(data, "flip", rnd)
        pool = toks[:40] if rnd.random() < 0.6 else toks  # headers and counts come first
        m = rnd.choice(pool)
        new = _replacement(m.group(), rnd)
        return data[: m.start()] + new + data[m.end():], f"number {m.group()[:20]!r} at {m.start()} -> {new!r}"
    if how == "count":
        if len(data) >= 84 and len(data) == 84 + 50 * int.from_bytes(data[80:84], "little"):
            # binary STL: the triangle count is a little-endian uint32 at byte 80
            x = int.from_bytes(data[80:84], "little")
            new = min(rnd.choice(COUNT_EDITS)(x) % 2**32, 2**32 - 1)
            return data[:80] + new.to_bytes(4, "little") + data[84:], f"STL triangle count {x} -> {new}"
        toks = list(COUNT.finditer(data[:65536]))
        if not toks:
            return mutate(data, "number", rnd)
        m = rnd.choice(toks)
        x = int(m.group(1))
        new = str(rnd.choice(COUNT_EDITS)(x)).encode()
        return data[: m.start(1)] + new + data[m.end(1):], f"count {m.group(0)[:30]!r} -> {new.decode()}"
    lines = data.split(b"\n")
    if how in ("delete-line", "duplicate-line", "swap-lines") and len(lines) > 1:
        i = rnd.randrange(len(lines))
        if how == "delete-line":
            del lines[i]
            what = f"deleted line {i + 1}"
        elif how == "duplicate-line":
            lines.insert(i, lines[i])
            what = f"duplicated line {i + 1}"
        else:
            j = rnd.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
            what = f"swapped lines {i + 1} and {j + 1}"
        return b"\n".join(lines), what
    if how in ("delete-line", "duplicate-line", "swap-lines"):
        return mutate(data, "flip", rnd)
    if how == "insert":
        i = rnd.randrange(n + 1)
        ins = rnd.choice(INSERTS) if rnd.random() < 0.7 else bytes(rnd.randrange(256) for _ in range(rnd.randrange(1, 64)))
        return data[:i] + ins + data[i:], f"inserted {ins[:16]!r} at {i}"
    if how == "zero":
        i = rnd.randrange(n)
        k = min(n - i, rnd.choice((1, 8, 64, 1024)))
        b[i:i + k] = bytes(k)
        return bytes(b), f"zeroed {k} bytes at {i}"
    if how == "repeat":
        i = rnd.randrange(n)
        k = min(n - i, rnd.choice((16, 256, 4096)))
        return data[:i + k] + data[i:i + k] * rnd.choice((1, 10)) + data[i + k:], f"repeated {k} bytes at {i}"
    raise ValueError(how)


def _mutate_zip(data: bytes, how: str, rnd: random.Random) -> tuple[bytes, str]:
    """Mutate one member of an .npz (its .npy header first, as a reader sees it) and zip it again."""
    src = zipfile.ZipFile(io.BytesIO(data))
    names = src.namelist()
    name = rnd.choice(names)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as dst:
        for m in names:
            body = src.read(m)
            if m == name:
                body, what = mutate(body, how, rnd)
            dst.writestr(m, body)
    return out.getvalue(), f"member {name}: {what}"


def _mutate_gzip(data: bytes, how: str, rnd: random.Random) -> tuple[bytes, str]:
    body, what = mutate(gzip.decompress(data), how, rnd)
    return gzip.compress(body), f"inside the gzip stream: {what}"


# -- the cases --------------------------------------------------------------------------------------

def _case_specs() -> list[tuple[str, str, str, bool]]:
    """(id, format, mutator, long) for every case; deterministic in FUZZ_SEED."""
    rnd = random.Random(FUZZ_SEED)
    specs = []
    for fmt in FORMATS:
        for k in range(DEFAULT_PER_FORMAT):
            specs.append((f"{fmt}-{k}", fmt, MUTATORS[(k * 3 + FORMATS.index(fmt)) % len(MUTATORS)], False))
        for k in range(LONG_PER_FORMAT):
            specs.append((f"{fmt}-long{k}", fmt, rnd.choice(MUTATORS), True))
    # a few more by default, so that every mutator runs at least six times in the default set
    for k, fmt in enumerate(("npz", "gii.gz", "srep-xml")):
        specs.append((f"{fmt}-inner{k}", fmt, "number", False))
    return specs


SPECS = _case_specs()


def _build(folder: Path, samples: dict, spec) -> tuple[list[str], Path, list[Path], str]:
    """Write the damaged pair into ``folder``: returns argv, cwd, the input files and a description."""
    cid, fmt, how, _ = spec
    rnd = random.Random(zlib.crc32(f"{FUZZ_SEED}:{cid}".encode()))
    a, b = samples[fmt]
    if fmt == "srep-xml":  # a whole s-rep folder: one of its four files is damaged
        da, db = folder / "a", folder / "b"
        shutil.copytree(a.parent, da), shutil.copytree(b.parent, db)
        victim = da / rnd.choice(("header.xml", "up.vtp", "down.vtp", "crest.vtp"))
        a2, b2 = da / "header.xml", db / "header.xml"
        inputs = sorted(da.iterdir()) + sorted(db.iterdir())
    else:
        a2, b2 = folder / f"a-{a.name}", folder / f"b-{b.name}"
        shutil.copy(a, a2), shutil.copy(b, b2)
        victim = a2
        inputs = [a2, b2]
    data = victim.read_bytes()
    inner = rnd.random() < 0.5 or "-inner" in cid
    if fmt == "npz" and inner:
        new, what = _mutate_zip(data, how, rnd)
    elif fmt == "gii.gz" and inner:
        new, what = _mutate_gzip(data, how, rnd)
    else:
        new, what = mutate(data, how, rnd)
    victim.write_bytes(new)
    desc = f"{victim.name}: {how}: {what}"
    medial = fmt in ("srep-xml", "srep-json", "m3d")
    if zlib.crc32(cid.encode()) % 4 == 0:  # every fourth case writes an output
        argv = ["interpolate", str(a2), str(b2), "-o", str(folder / ("out" if medial else "out.npz")), "--steps", "3"]
    else:
        argv = ["compare", str(a2), str(b2), "--json"]
    return argv, folder, inputs, desc


def _check_output(argv, r):
    """An accepted interpolate must have written something usable."""
    out = Path(argv[argv.index("-o") + 1])
    if out.suffix == ".npz":
        with np.load(out) as z:
            pos = z["positions"]
            assert pos.shape[0] == 3 and pos.ndim == 3 and np.isfinite(pos).all(), f"bad positions {pos.shape}{r.describe()}"
    else:
        files = os.listdir(out)
        assert any(f.endswith((".xml", ".srep.json", ".m3d")) for f in files), f"empty output {files}{r.describe()}"


def _judge(spec, built, r) -> tuple[str, str | None]:
    """("accepted" | "refused" | "failure", failure message)."""
    argv, folder, inputs, desc = built
    try:
        outcome = assert_clean(r)
        if outcome == "accepted":
            if argv[0] == "compare":
                doc = strict_json(r.stdout, r)
                assert set(doc["metrics"]) == {"rotational", "straight"}, f"metrics missing{r.describe()}"
            else:
                _check_output(argv, r)
        else:
            line = r.stderr.splitlines()[0]
            names = {p.name for p in inputs} | {Path(argv[1]).name, Path(argv[2]).name}
            assert any(n in line for n in names), f"the error names none of the inputs{r.describe()}"
        left = leftovers(folder)
        assert not left, f"left temporaries or locks {left}{r.describe()}"
        return outcome, None
    except AssertionError as exc:
        return "failure", f"[{spec[0]}] {desc}\n{exc}"


def _cause(msg: str) -> str:
    """A failure's cause, for grouping: the first line of the assertion with numbers and paths removed."""
    lines = msg.splitlines()
    head = lines[1] if len(lines) > 1 else lines[0]
    err = next((l for l in lines if l.strip().startswith("stderr:")), "")
    exit_line = next((l for l in lines if l.strip().startswith("exit:")), "")
    code = exit_line.split()[1] if exit_line else "?"
    sig = re.sub(r"/\S+|\b[\w.-]+\.(vtk|vtp|ply|obj|off|stl|gii|gz|csv|txt|npy|npz|xml|json|m3d)\b", "PATH", err)
    sig = re.sub(r"0x[0-9a-f]+|-?\d+(\.\d+)?(e[-+]?\d+)?", "N", sig)[:200]
    return f"{head.strip()[:80]} | exit {code} | {sig.strip()}"


class _Outcomes(dict):
    def __repr__(self):  # pytest prints fixture values in failure reports: keep it one line
        return f"<{len(self)} fuzz outcomes>"


@pytest.fixture(scope="module")
def fuzz_outcomes(request, tmp_path_factory):
    """Run every selected case on two warm zygotes; returns {id: (outcome, message)}; prints counts."""
    from concurrent.futures import ThreadPoolExecutor

    wanted = {it.callspec.params["cid"] for it in request.session.items
              if getattr(getattr(it, "module", None), "__name__", None) == __name__ and hasattr(it, "callspec") and "cid" in it.callspec.params}
    specs = [s for s in SPECS if s[0] in wanted]
    root = tmp_path_factory.mktemp("fuzz")
    samples = make_samples(root / "_samples")
    pool = ZygotePool(2)
    results = {}

    def one(spec):
        folder = root / spec[0]
        folder.mkdir()
        built = _build(folder, samples, spec)
        before = {p: sha256(p) for p in built[2]}
        r = pool.run(built[0], built[1])
        outcome, msg = _judge(spec, built, r)
        changed = [p.name for p, h in before.items() if not p.exists() or sha256(p) != h]
        if changed and outcome != "failure":
            outcome, msg = "failure", f"[{spec[0]}] {built[3]}\ninputs modified: {changed}{r.describe()}"
        return spec[0], (outcome, msg)

    try:
        with ThreadPoolExecutor(2) as ex:
            for cid, res in ex.map(one, specs):
                results[cid] = res
    finally:
        pool.close()
    counts = collections.Counter(o for o, _ in results.values())
    causes = collections.Counter(_cause(m) for o, m in results.values() if o == "failure")
    lines = [f"fuzz (FUZZ_SEED={FUZZ_SEED}): {len(results)} cases, {counts['accepted']} accepted, "
             f"{counts['refused']} refused, {counts['failure']} failures"]
    lines += [f"  {n:4d} x {c}" for c, n in causes.most_common()]
    per_fmt = collections.Counter((s[1], results[s[0]][0]) for s in specs)
    lines.append("  per format (accepted/refused/failures): " + ", ".join(
        f"{f} {per_fmt[(f, 'accepted')]}/{per_fmt[(f, 'refused')]}/{per_fmt[(f, 'failure')]}" for f in FORMATS
        if any(s[1] == f for s in specs)))
    reporter = request.config.pluginmanager.get_plugin("terminalreporter")
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    with capture.global_and_fixture_disabled():  # the counts are the report: shown with or without -s
        for line in lines:
            reporter.write_line(line) if reporter is not None else print(line)
    return _Outcomes(results)


@pytest.mark.parametrize("cid", [pytest.param(s[0], marks=pytest.mark.fuzz) if s[3] else s[0] for s in SPECS])
def test_fuzz(cid, fuzz_outcomes):
    outcome, msg = fuzz_outcomes[cid]
    assert outcome in ("accepted", "refused"), msg


def test_mutators_are_seeded_and_change_the_file():
    """The harness itself: a mutation is a pure function of its seed, and it damages the file."""
    data = (Path(__file__).parent / "data" / "bent" / "g01_bent00.vtk").read_bytes()
    for how in MUTATORS:
        first = mutate(data, how, random.Random(7))
        assert first == mutate(data, how, random.Random(7))
        assert any(mutate(data, how, random.Random(s))[0] != data for s in range(5)), how
    assert len([s for s in SPECS if not s[3]]) >= 60 and len([s for s in SPECS if s[3]]) >= 1000
