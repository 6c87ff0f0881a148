"""``python -m solver fuzz``: seeded mutation fuzzing of ``check``.

Each input is a valid small study mutated at one to three random places (a value
replaced by one of a pool of hostile values, a key removed or misspelt, an array
emptied or repeated, or bytes of the TOML text flipped, cut or inserted); one input in
five also gets a damaged wrench table (a hostile cell, a repeated or missing line, a
stray byte). Each one is
written to a file and checked in this process exactly as ``python -m solver check``
does. An input passes when check exits 0 (accepted) or 2 (refused on one line); it
fails on exit 1 (an uncaught exception), on more than one stderr line for a refusal, or
when it runs longer than the hang limit: 5 s of CPU time (wall time on a shared,
loaded machine says more about the other processes than about the input), with a 60 s
wall-clock backstop for an input that would block without computing.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import random
import signal
import struct
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import tomli_w

HANG_S = 5.0  # s of CPU time: a hang computes (or spins); a loaded machine only waits
WALL_LIMIT_S = 60.0  # s of wall time: the backstop for a hang that blocks without CPU


class _Hang(BaseException):
    """Raised by the alarm inside a check that runs too long (not an Exception, so the
    CLI's own handler does not turn it into an internal error)."""


# ----------------------------------------------------------------------------- base
def _stl(tris) -> bytes:
    out = [b"cablegrasp fuzz".ljust(80, b" "), struct.pack("<I", len(tris))]
    for t in tris:
        out.append(struct.pack("<12fH", 0, 0, 0, *t[0], *t[1], *t[2], 0))
    return b"".join(out)


def _box(lo, hi):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
         (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    tris = []
    for a, b, c, d in ((0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5),
                       (0, 4, 7, 3)):
        tris += [(v[a], v[b], v[c]), (v[a], v[c], v[d])]
    return tris


WRENCH_TABLE = ("waypoint,gripper,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n"
                "1,a,0,1,0,0,0,0\n2,a,0,2,1,0,0.01,0\n")
CSV_CELLS = ["", "x", "nan", "inf", "-inf", "1e307", "1e400", "-0", "0x10", "1,2", '"',
             "99999999999999999999", "a", "b", "c", "\x00", "é", " 1 "]


def _table_text(rng: random.Random) -> bytes:
    """The wrench table, hostile in one cell, one line or a few bytes (1 in 5 inputs)."""
    if rng.random() >= 0.2:
        return WRENCH_TABLE.encode()
    rows = [r.split(",") for r in WRENCH_TABLE.strip().split("\n")]
    choice = rng.random()
    if choice < 0.6:
        r = rng.randrange(len(rows))
        rows[r][rng.randrange(len(rows[r]))] = rng.choice(CSV_CELLS)
    elif choice < 0.8:
        rows.insert(rng.randrange(1, len(rows) + 1), list(rng.choice(rows)))
    else:
        del rows[rng.randrange(len(rows))]
    text = "\n".join(",".join(r) for r in rows).encode("utf-8", "replace")
    if rng.random() < 0.2:
        i = rng.randrange(len(text) + 1)
        text = text[:i] + bytes([rng.randrange(256)]) + text[i:]
    return text


def write_base_files(folder: Path) -> None:
    """The plug mesh (30 × 20 × 50 mm), its two side patches and a wrench table."""
    box = _box((-15.0, -10.0, -50.0), (15.0, 10.0, 0.0))
    (folder / "plug.stl").write_bytes(_stl(box))
    (folder / "jaw_a.stl").write_bytes(_stl([t for t in box if all(p[0] == 15 for p in t)]))
    (folder / "jaw_b.stl").write_bytes(_stl([t for t in box if all(p[0] == -15 for p in t)]))
    (folder / "w.csv").write_text(WRENCH_TABLE)


def _pose(p, rpy=("0 deg", "0 deg", "0 deg")) -> dict:
    return {"position": list(p), "rpy": list(rpy)}


def base_scenario() -> dict:
    """A small valid study using every table of the format."""
    return {
        "schema": "cablegrasp.scenario/1", "name": "fuzz",
        "settings": {"waypoints": 4, "elements": 10, "friction": 0.5, "pressure": "uniform",
                     "gravity": ["0 m/s^2", "0 m/s^2", "-9.81 m/s^2"],
                     "mating_wrench": ["0 N", "0 N", "-75 N", "0 N*m", "0 N*m", "0 N*m"],
                     "contact_method": "exact", "safety_factor": 2, "twists": 100,
                     "ls_vertices": 20, "motion": {"removal_speed": "0.1 m/s"}},
        "plugs": [{"name": "box", "mesh": "plug.stl", "mesh_unit": "mm", "mass": "0.1 kg",
                   "cci": {"position": ["0 mm", "0 mm", "-50 mm"],
                           "rpy": ["180 deg", "0 deg", "0 deg"]},
                   "surface_pairs": [
                       {"name": "SP1", "jaw_a": "jaw_a.stl", "jaw_b": "jaw_b.stl",
                        "grasp_axis": [1, 0, 0], "approach": [0, 0, 1],
                        "finger_length": "40 mm"},
                       {"name": "SP2", "jaw_a_faces": [8, 9], "jaw_b_faces": [10, 11]}]}],
        "cables": [
            {"name": "auto", "type": "HV-50-Cu", "length": "0.5 m", "plug_a": "box",
             "plug_b": "box",
             "end_a": {"supply": _pose(["0 m", "0 m", "0 m"], ["0 deg", "90 deg", "0 deg"]),
                       "mating": _pose(["0.1 m", "0 m", "0.1 m"]),
                       "removal_height": "50 mm"},
             "end_b": {"supply": {"position": ["0.3 m", "0 m", "0 m"],
                                  "quat_wxyz": [0.7071067811865476, 0, -0.7071067811865476, 0]},
                       "mating": _pose(["0.2 m", "0 m", "0.1 m"])},
             "delays": [{"gripper": "a", "from_waypoint": 2, "to_waypoint": 3,
                         "delay": "0.05 s"}]},
            {"name": "explicit", "EA": "3 MN", "EI1": "0.4 N*m^2", "EI2": "0.6 N*m^2",
             "GJ": "0.3 N*m^2", "rho_L": "0.3 kg/m", "length": "0.3 m",
             "waypoints": [{"end_a": _pose([0, 0, 0]),
                            "end_b": _pose([0, 0, 0.3], ["180 deg", "0 deg", "0 deg"])}]},
            {"name": "table", "type": "HV-50-Al", "length": "0.4 m", "plug_a": "box",
             "wrench_table": "w.csv"}],
        "selection": {"catalogue": "all", "friction_min": 0.3},
        "scene": [{"name": "table", "mesh": "plug.stl", "mesh_unit": "mm"}],
    }


# ----------------------------------------------------------------------------- mutation
HOSTILE = [
    0, -1, 1, 2, 3, 15, 2**31, 2**63 - 1, -2**63, 10**30, 0.0, -0.0, 0.5, 1e-320, 1e308,
    -1e308, float("nan"), float("inf"), float("-inf"), True, False, "", " ", "0", "1e400",
    "nan", "inf m", "10**400 m", "9**9**9 m", "2**2**2**2 m", "1 nm", "1e9 m", "-5 mm",
    "0.3 kg", "3 N", "1.2 N*m^2", "90 deg", "1e6 s", "5 m/s^2", "20 MPa", "m", "mm",
    "meter", "deg", "N*m", "kg/m", "1/0 m", "(1 m", "m^(9**9)", "1 m +", "\x00", "\x07",
    "a" * 300, "é", "../../etc/passwd", "plug.stl", "jaw_a.stl", "w.csv", "/dev/zero",
    "/nonexistent/x.stl", "all", "hertz", "uniform", "lp", "hull", "a", "b", "c", [], [0],
    [0, 0, 0], [1, 0, 0], [0, 0, 0, 0], ["0 m", "0 m"], ["1 m"] * 3, ["0 N"] * 6,
    [[[[[[0]]]]]], [{}], {}, {"position": [0, 0, 0]}, {"x": 1},
]
TEXT_SNIPPETS = [b"[", b"]", b"=", b'"', b"\n[settings]\n", b"\n[[cables]]\n", b"\x00",
                 b"\xff\xfe", b"\xef\xbb\xbf", b"[" * 200, b"{a = " * 50, b"'''", b"\\u0000",
                 b"\r", b"# comment\n", b"x = 1\n"]


def _paths(node, out: list | None = None) -> list:
    """Every (container, key) in the document, depth first (a container before its
    contents). One list, no generator per level: listing the ~400 places of the study
    was half of a mutation's cost."""
    out = [] if out is None else out
    if isinstance(node, dict):
        for k in list(node):
            out.append((node, k))
            _paths(node[k], out)
    elif isinstance(node, list):
        for i in range(len(node)):
            out.append((node, i))
            _paths(node[i], out)
    return out


def _tree_copy(node):
    """A deep copy of a document of dicts, lists and immutable leaves (what TOML reads
    and the mutations put in); anything else goes through :func:`copy.deepcopy`. Shared
    sub-objects are copied apart (the documents fuzzed here have none)."""
    if isinstance(node, dict):
        return {k: _tree_copy(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_tree_copy(v) for v in node]
    if node is None or isinstance(node, str | int | float | bytes):
        return node
    return copy.deepcopy(node)


def mutate(doc: dict, rng: random.Random) -> dict:
    """``doc`` changed at 1–3 random places (a deep copy)."""
    doc = _tree_copy(doc)
    for _ in range(rng.choice((1, 1, 2, 3))):
        places = _paths(doc)
        if not places:
            break
        parent, key = rng.choice(places)
        op = rng.random()
        if op < 0.55:
            parent[key] = _tree_copy(rng.choice(HOSTILE))
        elif op < 0.7:
            del parent[key]
        elif op < 0.8 and isinstance(parent, dict):
            parent[key + rng.choice(("x", "_", "s"))] = parent.pop(key)  # a typo'd key
        elif op < 0.9 and isinstance(parent[key], list):
            parent[key] = parent[key] * rng.choice((0, 2, 50))
        else:
            v = parent[key]
            if isinstance(v, int | float) and not isinstance(v, bool):
                parent[key] = v * rng.choice((-1, 10.0**rng.randint(-30, 30)))
            else:
                parent[key] = str(v)
    return doc


def _text(doc: dict, rng: random.Random) -> bytes:
    try:
        text = tomli_w.dumps(doc).encode("utf-8", "surrogatepass")
    except (TypeError, ValueError):  # e.g. nan in a place tomli_w refuses
        text = json.dumps(doc, default=str).encode()
    if rng.random() < 0.25:  # byte-level damage on top
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(text) + 1)
            choice = rng.random()
            if choice < 0.4:
                text = text[:i] + rng.choice(TEXT_SNIPPETS) + text[i:]
            elif choice < 0.7:
                text = text[:i] + text[i + rng.randint(1, 20):]
            else:
                text = text[:i] + bytes([rng.randrange(256)]) + text[i + 1:]
    return text


# ----------------------------------------------------------------------------- running
@dataclass
class FuzzReport:
    inputs: int = 0
    accepted: int = 0
    refused: int = 0
    failures: list[dict] = field(default_factory=list)  # uncaught errors, bad messages
    hangs: list[dict] = field(default_factory=list)
    slowest_s: float = 0.0
    seconds: float = 0.0

    def ok(self) -> bool:
        return not self.failures and not self.hangs

    def summary(self) -> str:
        return (f"{self.inputs} inputs in {self.seconds:.0f} s: {self.accepted} accepted, "
                f"{self.refused} refused (exit 2), {len(self.failures)} uncaught/bad "
                f"messages, {len(self.hangs)} hangs over {HANG_S:g} s CPU; slowest "
                f"{self.slowest_s:.2f} s CPU")


def check_in_process(path: Path) -> tuple[int, str, float]:
    """``python -m solver check path`` in this process: (exit code, stderr, CPU seconds);
    exit code -1 for a hang."""
    from solver.cli import main

    err = io.StringIO()
    t0 = time.process_time()
    try:
        with _time_limit(), contextlib.redirect_stdout(io.StringIO()), \
                contextlib.redirect_stderr(err):
            code = main(["check", str(path)])
    except _Hang:
        code = -1
    return code, err.getvalue(), time.process_time() - t0


@contextlib.contextmanager
def _time_limit():
    """Raise _Hang after HANG_S of this process's CPU time or WALL_LIMIT_S of wall time."""
    old = {sig: signal.signal(sig, _alarm) for sig in (signal.SIGPROF, signal.SIGALRM)}
    signal.setitimer(signal.ITIMER_PROF, HANG_S)
    signal.setitimer(signal.ITIMER_REAL, WALL_LIMIT_S)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.setitimer(signal.ITIMER_REAL, 0)
        for sig, handler in old.items():
            signal.signal(sig, handler)


def parse_in_process(path: Path) -> tuple[int, str, float]:
    """The reading half of ``check`` (parse, validate, summarise; no meshes): the same
    exit codes, at a tenth of the cost."""
    import traceback

    from solver.errors import InputError
    from solver.scenario import load_scenario
    from solver.summary import scenario_summary

    t0 = time.process_time()
    try:
        with _time_limit():
            scenario_summary(load_scenario(path))
        code, err = 0, ""
    except InputError as exc:
        code, err = 2, f"error: {exc.one_line()}\n"
    except _Hang:
        code, err = -1, ""
    except Exception:  # noqa: BLE001 - exactly what the fuzzer looks for
        code, err = 1, traceback.format_exc()
    return code, err, time.process_time() - t0


def _alarm(signum, frame):
    raise _Hang()


def run_fuzz(n: int, *, seed: int = 0, seconds: float | None = None,
             save: Path | None = None, progress=None, full_every: int = 1) -> FuzzReport:
    """Fuzz ``check`` with ``n`` inputs (or until ``seconds`` have passed).

    ``full_every``: every k-th input goes through the whole ``check`` (meshes, patches,
    trajectories); the others through its reading half only (`parse_in_process`).
    """
    import warnings

    rng = random.Random(seed)
    rep = FuzzReport()
    t0 = time.perf_counter()
    base = base_scenario()
    with tempfile.TemporaryDirectory(prefix="cablegrasp-fuzz-") as tmp, \
            warnings.catch_warnings():
        warnings.simplefilter("ignore")
        folder = Path(tmp)
        write_base_files(folder)
        path = folder / "input.toml"
        # warm-up, not counted: the first check of a process imports and compiles the
        # solver (seconds), which is no property of any input
        path.write_bytes(tomli_w.dumps(base).encode())
        check_in_process(path)
        for i in range(n):
            if seconds is not None and time.perf_counter() - t0 > seconds:
                break
            text = _text(mutate(base, rng), rng)
            path.write_bytes(text)
            (folder / "w.csv").write_bytes(_table_text(rng))
            full = i % full_every == 0
            code, err, dt = check_in_process(path) if full else parse_in_process(path)
            rep.inputs += 1
            rep.slowest_s = max(rep.slowest_s, dt)
            lines = [ln for ln in err.splitlines() if ln.strip()]
            record = {"input": i, "seed": seed, "exit": code, "stderr": err[-2000:]}
            if code == -1:
                rep.hangs.append(record)
            elif code == 0:
                rep.accepted += 1
            elif code == 2 and len(lines) == 1 and lines[0].startswith("error: "):
                rep.refused += 1
            else:
                rep.failures.append(record)
            if save is not None and code not in (0, 2):
                save.mkdir(parents=True, exist_ok=True)
                (save / f"input_{seed}_{i}.toml").write_bytes(text)
                (save / f"input_{seed}_{i}.w.csv").write_bytes((folder / "w.csv").read_bytes())
            rep.seconds = time.perf_counter() - t0
            if progress is not None and (i + 1) % 500 == 0:
                progress(rep)
    rep.seconds = time.perf_counter() - t0
    return rep


def fuzz_command(args) -> int:
    def progress(rep: FuzzReport) -> None:
        print(rep.summary(), flush=True)

    rep = run_fuzz(args.n, seed=args.seed, seconds=args.seconds, save=args.save,
                   progress=None if args.quiet else progress, full_every=args.full_every)
    print(rep.summary())
    for f in (rep.failures + rep.hangs)[:10]:
        print(f"input {f['input']} (seed {f['seed']}): exit {f['exit']}: "
              f"{f['stderr'].strip().splitlines()[-1] if f['stderr'].strip() else ''}")
    return 0 if rep.ok() else 1
