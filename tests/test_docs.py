"""Every Python example in README.md and docs/*.md runs (each file's blocks in order, in one
namespace, as a reader would paste them), and every command in their ``text`` blocks of
``kinedyn ...`` lines runs with exit status 0: the documents cannot rot."""
from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from kinedyn import cli

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)


def blocks(path: Path, lang: str) -> list[str]:
    return [body for kind, body in FENCE.findall(path.read_text()) if kind == lang]


def test_the_readme_has_examples():
    assert len(blocks(ROOT / "README.md", "python")) >= 3


@pytest.mark.parametrize("path", [p for p in DOCS if blocks(p, "python")],
                         ids=lambda p: p.name)
def test_python_examples_run(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    namespace: dict = {"__name__": "__main__"}
    for k, code in enumerate(blocks(path, "python")):
        try:
            exec(compile(code, f"{path.name}, python block {k + 1}", "exec"), namespace)
        except Exception as exc:  # say which block
            raise AssertionError(f"{path.name} python block {k + 1} failed: {exc!r}\n{code}")


def commands(path: Path) -> list[str]:
    out = []
    for body in blocks(path, "text"):
        for line in body.splitlines():
            line = line.split("  #", 1)[0].strip()
            if line.startswith("kinedyn ") and "path/to" not in line:
                out.append(line)
    return out


CMDS = [(p.name, c) for p in DOCS for c in commands(p)]


@pytest.mark.parametrize("doc, line", CMDS, ids=[f"{d}: {c}" for d, c in CMDS])
def test_documented_commands_run(doc, line, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = shlex.split(line)[1:]
    if argv and argv[0] in ("bench", "tour", "warmup"):
        pytest.skip("run elsewhere (tests/test_tour.py, tests/test_core_cache.py); bench "
                    "only times")
    assert cli.main(argv) == 0, capsys.readouterr().err
