"""Fresh host pages with and without numpy's huge-page advice (delaymap.host_memory).

    python benchmarks/host_pages.py

In a fresh process per setting (``NUMPY_MADVISE_HUGEPAGE`` 1 and 0), after a 2000-member
resumable run with exponents (so that the process holds what a survey's does), makes four new
552,098 x 12 float64 arrays (53 MB, the size of that run's tangent history), keeping each, and
times their first touch (``fill``); then, four times each, Taichi's ``to_numpy`` of the run's
tangent ring (a copy kernel into a fresh array, written by Taichi's threads) and the take of the
run's tangent rows through :func:`delaymap.host_view.host_view` (numpy, into a fresh array, as
:class:`delaymap.ring_rows.RingRows` reads them). Prints the medians per setting.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

RUN = """
import json, time
import numpy as np
from delaymap import integrate_ensemble, make_members
rng = np.random.default_rng(2)
members = make_members(tau=rng.uniform(0.5, 5.0, 2000), alpha=0.3, m=1.5,
                       inertia=(0.8, 0.5, 0.4))
rows = integrate_ensemble(members, T=20.0, h=0.01, lyapunov=True, resumable=True).grid
rows = rows.tangent_rows
touch, to_numpy, take, kept = [], [], [], []
for _ in range(4):
    t0 = time.perf_counter()
    a = np.empty(rows.shape)
    a.fill(0.0)
    touch.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    b = rows._ring.to_numpy()
    to_numpy.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    c = rows[np.arange(len(rows))]
    take.append(time.perf_counter() - t0)
    kept += [a, b, c]
print(json.dumps({"touch": sorted(touch), "to_numpy": sorted(to_numpy), "take": sorted(take),
                  "ring_mb": b.nbytes / 1e6}))
"""


def main() -> int:
    for advice in ("1", "0"):
        env = dict(os.environ, NUMPY_MADVISE_HUGEPAGE=advice)
        out = subprocess.run([sys.executable, "-c", RUN], check=True, capture_output=True,
                             text=True, env=env).stdout
        r = json.loads(out.strip().splitlines()[-1])
        med = {k: 1e3 * (v[1] + v[2]) / 2 for k, v in r.items() if k != "ring_mb"}
        print(f"NUMPY_MADVISE_HUGEPAGE={advice}: first touch of a fresh 53 MB array by numpy "
              f"{med['touch']:.1f} ms; Taichi's to_numpy of the {r['ring_mb']:.0f} MB tangent "
              f"ring {med['to_numpy']:.1f} ms; the rows' take through host_view "
              f"{med['take']:.1f} ms (medians of 4; all: "
              + "; ".join(f"{k} " + ", ".join(f"{1e3 * x:.0f}" for x in r[k])
                          for k in ("touch", "to_numpy", "take")) + " ms)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
