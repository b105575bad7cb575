"""The lane kernel's device tables in the default survey: the seconds spent making and freeing
them, with the tables reused (delaymap.ndarray_pool) and without (an earlier tree).

    python benchmarks/table_reuse.py [BEFORE_COMMIT]

Runs the default survey (no report) once in a fresh process per tree, this one and
BEFORE_COMMIT (default 9dc3e5d, the last commit before the tables were reused; exported with
``git archive``), and times, inside ``layout_lanes.run_lanes``, every call that makes a table
(``ti.ndarray``, and in this tree ``NdarrayPool.table``, ``.filled`` and ``.ring``, their fills
included; before, the NaN tables' fill after ``ti.ndarray`` is not counted) and every call that
frees them (``release_ndarrays`` before, ``NdarrayPool.give_back`` now). Prints both trees'
seconds and counts, and the survey's wall time (noisy here: the same survey scatters by 10-20%
between runs on this shared machine, more than the difference measured).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

from tree_import import PREAMBLE, ROOT, export

RUN = PREAMBLE + """
import tempfile, time, json
from delaymap import layout_lanes
from delaymap.spec import load_spec
from delaymap.survey import run_survey
import taichi as ti

spent = {"make": 0.0, "free": 0.0, "made": 0, "freed": 0}
depth = [0]

def timed(fn, part):
    def wrapper(*a, **k):  # only the outermost timed call counts
        depth[0] += 1
        t0 = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            depth[0] -= 1
            if not depth[0]:
                spent[part] += time.perf_counter() - t0
                spent["made" if part == "make" else "freed"] += 1
    return wrapper

ti.ndarray = timed(ti.ndarray, "make")  # run_lanes imports taichi's module at each call
if hasattr(layout_lanes, "release_ndarrays"):  # the tree before the pool
    layout_lanes.release_ndarrays = timed(layout_lanes.release_ndarrays, "free")
else:
    from delaymap import ndarray_pool

    P = ndarray_pool.NdarrayPool
    for name in ("table", "filled", "ring"):
        setattr(P, name, timed(getattr(P, name), "make"))
    P.give_back = timed(P.give_back, "free")
with tempfile.TemporaryDirectory() as tmp:
    t0 = time.perf_counter()
    run_survey(load_spec().replace(out=tmp + "/s"), progress=False, report=False)
    spent["wall"] = time.perf_counter() - t0
print(json.dumps(spent))
"""


def measure(tree: str) -> dict:
    """The figures of one tree ("" for this one)."""
    out = subprocess.run([sys.executable, "-c", RUN, tree], check=True, cwd=ROOT,
                         capture_output=True, text=True).stdout
    import json

    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str]) -> int:
    before = argv[1] if len(argv) > 1 else "9dc3e5d"
    with tempfile.TemporaryDirectory() as tmp:
        tree = export(before, Path(tmp) / "tree")
        for name, root in ((before, str(tree)), ("this tree", "")):
            s = measure(root)
            print(f"{name}: making tables {s['make']:.2f} s ({s['made']} "
                  f"calls), freeing {s['free']:.2f} s "
                  f"({s['freed']} calls), together {s['make'] + s['free']:.2f} s; survey wall "
                  f"{s['wall']:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
