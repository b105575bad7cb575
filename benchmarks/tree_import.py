"""What the benchmarks that compare two trees share: an earlier commit exported with ``git
archive``, and the lines a benchmark's child process starts with to import it.

A child runs ``python -c RUN TREE`` where RUN begins with :data:`PREAMBLE`: with TREE non-empty,
delaymap is imported from TREE/src (delaymap.kernels lives at the tree's top level); with TREE
empty, from the installed package (this tree).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PREAMBLE = """
import sys
root = sys.argv[1]
if root:
    sys.path.insert(0, root + "/src")
import delaymap
if root:
    delaymap.__path__.append(root)
"""


def export(commit: str, dest: Path) -> Path:
    """The tree of ``commit`` written into ``dest`` (created); returns ``dest``."""
    dest.mkdir(parents=True)
    archive = subprocess.run(["git", "archive", commit], check=True, capture_output=True,
                             cwd=ROOT).stdout
    subprocess.run(["tar", "-x", "-C", dest], input=archive, check=True)
    return dest
