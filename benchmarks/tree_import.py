"""What the benchmarks that compare two trees share: an earlier commit exported with ``git
archive``, and the lines a benchmark's child process starts with to import it.

A child runs ``python -c RUN TREE`` where RUN begins with :data:`PREAMBLE`: with TREE non-empty,
delaymap is imported from TREE/src (delaymap.kernels lives at the tree's top level); with TREE
empty, from the installed package (this tree).
"""

from __future__ import annotations

import os
import shutil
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


def share_numba_cache(tree: Path) -> tuple[list[str], list[str]]:
    """Give ``tree`` this tree's on-disk numba cache for every module whose source is the same
    in both (the cache files copied into the tree's ``__pycache__``, the tree's source given
    this tree's modification time, which numba's index checks), so that neither tree's first
    run pays a numba compilation a user's installed copy would not (the Floquet loop's is about
    4 s). Returns (modules shared, modules with a cache here whose source differs there: those
    compile in the tree's first run)."""
    here = ROOT / "src" / "delaymap"
    there = Path(tree) / "src" / "delaymap"
    caches: dict[str, list[Path]] = {}
    for f in sorted((here / "__pycache__").glob("*.nb[ic]")):
        caches.setdefault(f.name.split(".", 1)[0], []).append(f)
    shared, differ = [], []
    for module, files in caches.items():
        ours, theirs = here / f"{module}.py", there / f"{module}.py"
        if not theirs.exists() or ours.read_bytes() != theirs.read_bytes():
            differ.append(module)
            continue
        (there / "__pycache__").mkdir(exist_ok=True)
        for f in files:
            shutil.copy2(f, there / "__pycache__" / f.name)
        st = ours.stat()
        os.utime(theirs, (st.st_atime, st.st_mtime))
        shared.append(module)
    return shared, differ
