"""Seeded mutation fuzzing of ``check`` (solver/fuzz.py): no uncaught exception, no hang,
every refusal one line. 2000 inputs per run (every 10th through the whole check, the
others through its reading half); ``python -m solver fuzz --n 100000`` does more offline.
"""

from __future__ import annotations

import random

from solver import fuzz


def test_fuzz_2000_inputs_no_uncaught_exception_no_hang():
    rep = fuzz.run_fuzz(2000, seed=20261215, full_every=10)
    assert rep.inputs == 2000
    assert rep.ok(), rep.summary() + "\n" + "\n".join(
        f["stderr"] for f in (rep.failures + rep.hangs)[:3])
    # the mutations reach both outcomes: many refusals and some accepted variants
    assert rep.refused > 1000 and rep.accepted > 20, rep.summary()


def test_mutation_is_seeded_and_changes_the_document():
    base = fuzz.base_scenario()
    a = [fuzz.mutate(base, random.Random(7)) for _ in range(3)]
    b = [fuzz.mutate(base, random.Random(7)) for _ in range(3)]
    assert a == b
    assert all(m != base for m in a)
    assert fuzz.base_scenario() == base  # the base itself is never changed


def test_a_hang_is_caught_and_reported(tmp_path, monkeypatch):
    """The CPU-time limit ends a check that computes too long, the wall-clock backstop
    one that blocks; both count as hangs."""
    import time

    import solver.cli

    def spin(args):
        while True:
            pass

    monkeypatch.setattr(fuzz, "HANG_S", 0.2)
    monkeypatch.setattr(solver.cli, "_check", spin)
    code, _, cpu = fuzz.check_in_process(tmp_path / "x.toml")
    assert code == -1 and cpu < 2
    monkeypatch.setattr(fuzz, "WALL_LIMIT_S", 0.3)
    monkeypatch.setattr(solver.cli, "_check", lambda args: time.sleep(5) or 0)
    t0 = time.perf_counter()
    code, _, _ = fuzz.check_in_process(tmp_path / "x.toml")
    assert code == -1 and time.perf_counter() - t0 < 3
