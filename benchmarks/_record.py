"""Shared by the validation benchmarks: docs/results/sph_validation.md holds one section
per problem between ``<!-- name:begin -->`` and ``<!-- name:end -->``; each benchmark
replaces its own section and leaves the others alone."""

import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"
RECORD = RESULTS / "sph_validation.md"

_PREAMBLE = """# SPH validation: Sedov–Taylor, Evrard, relaxed polytropes

Measured with the engine (`build/tdek`) driven by the scripts in `benchmarks/`; each
section below is written by the script named in it, with the command that produced it.
The analysis functions are in `pytdek/validation.py`; the small-N smoke versions are
`tests/test_sph_validation.py`.

"""


def command_line() -> str:
    return "python " + " ".join([str(Path(sys.argv[0]).resolve().relative_to(ROOT))] + sys.argv[1:])


def provenance() -> str:
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                                capture_output=True, text=True).stdout.strip()
    except OSError:
        commit = "unknown"
    text = (f"Command: `{command_line()}` — commit {commit}, "
            f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.node() or 'host'}")
    if "--reuse" in sys.argv:
        text += (" (`--reuse`: analysis of the engine runs already under `out/bench/`, made with "
                 "the namelists the script writes there)")
    return text


def write_section(name: str, text: str, record: Path = RECORD) -> None:
    """Replace (or append) the section ``name`` of ``record`` (docs/results/sph_validation.md)."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    body = f"{begin}\n{text.rstrip()}\n{end}\n"
    old = record.read_text() if record.exists() else (_PREAMBLE if record == RECORD else "")
    if begin in old and end in old:
        head, rest = old.split(begin, 1)
        tail = rest.split(end, 1)[1].lstrip("\n")
        new = head + body + ("\n" + tail if tail else "")
    else:
        new = old.rstrip() + "\n\n" + body
    record.write_text(new)


def md_table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)
