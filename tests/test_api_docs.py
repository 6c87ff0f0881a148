"""The example in docs/api.md runs as written."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "api.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_the_example_runs(capsys):
    blocks = python_blocks(DOC.read_text(encoding="utf-8"))
    assert len(blocks) == 1
    namespace: dict = {}
    exec(compile(blocks[0], str(DOC), "exec"), namespace)  # noqa: S102 - our own docs
    out = capsys.readouterr().out
    assert "cable 1, gripper a, SP2: max" in out and "with EI1 x 1.5:" in out
    # the example's claims hold: the stiffer cable needs a different force
    c1, c1s = namespace["c1"], namespace["c1_stiffer"]
    assert (c1.grippers["a"].pair("SP2").forces != c1s.grippers["a"].pair("SP2").forces).any()
    assert namespace["seen"] == sorted(namespace["seen"])
