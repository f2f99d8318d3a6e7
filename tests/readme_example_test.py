"""The README's sample `m3p run` output against the current binary (issue 17: the README's examples come
from the binary, and this test fails when they drift).

The README's block under "What `m3p run` shows" is compared with `m3p run --threads 2` line by line: every
README line must appear in the output, in order ("..." in the README stands for lines left out). Only
what depends on the machine is masked: every number of seconds or milliseconds (compute and wall times,
the replan table's timing columns). Steps, modes, poses, errors and distances must match.
"""
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
M3P = os.environ.get("M3P_CLI", str(ROOT / "build" / "m3p"))

_TIMES = [(re.compile(r"\d+(\.\d+)? (ms|s)\b"), r"T \2")]


def mask(line: str) -> str:
    for pattern, repl in _TIMES:
        line = pattern.sub(repl, line)
    return re.sub(r"\s+", " ", line).strip()


def readme_block() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## What `m3p run` shows", 1)[1]
    block = section.split("```", 2)[1]
    return [l for l in block.splitlines() if l.strip()]


def test_readme_run_example_matches_the_binary():
    out = subprocess.run([M3P, "run", "--threads", "2"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    produced = [mask(l) for l in out.stdout.splitlines() if l.strip()]
    at = 0
    for want in readme_block():
        if want.strip() == "...":
            continue
        w = mask(want)
        while at < len(produced) and produced[at] != w:
            at += 1
        assert at < len(produced), (
            f"README.md line not produced by `m3p run --threads 2` (in order): {want!r}\n"
            "regenerate the README block from the binary's output")
        at += 1


if __name__ == "__main__":
    sys.exit(subprocess.call([sys.executable, "-m", "pytest", "-q", __file__]))
