"""Cost of recording a finished chunk, at 1 chunk and at 100,000 chunks already recorded.

A session appends one fsynced journal line per chunk (:meth:`SurveyStore.append_record`) and
folds the journal into the manifest once at the end (:meth:`SurveyStore.write_manifest`).
Before, the whole manifest was rewritten and fsynced after every chunk: quadratic in the chunk
count. This prints the time per record near the start and near the end of N records, the time
of one full manifest write at N records (what every chunk used to cost), and the time to read
the manifest back with its journal (a resume's first step).

    python benchmarks/journal_cost.py [N_CHUNKS]      (default 100000)

Writes only into a temporary directory.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

from delaymap.manifest import new_manifest
from delaymap.spec import spec_from_dict
from delaymap.store import SurveyStore
from delaymap.survey import plan_chunks

SAMPLE = 500  # records timed at each end


def _record(k: int) -> dict:
    return {"file": f"chunk-{k:05d}.parquet", "rows": 1, "ids": [k], "ids_digest": "0" * 64,
            "bytes": 4096, "sha256": "0" * 64}


def main(argv: list[str]) -> int:
    n = int(argv[0]) if argv else 100_000
    spec = spec_from_dict({"grid": {"tau": [1.0], "alpha": {"start": 0.01, "stop": 1.0,
                                                             "num": n},
                                    "m": [1.0], "inertia": [0.8, 0.5, 0.4]},
                           "integration": {"T": 50.0}, "run": {"chunk_size": 1}})
    with tempfile.TemporaryDirectory() as tmp:
        store = SurveyStore(Path(tmp))
        manifest = new_manifest(spec, plan_chunks(spec, 2**30))
        store.write_manifest(manifest)
        times = []
        t_all = time.perf_counter()
        for k in range(n):
            t0 = time.perf_counter()
            manifest["done"][str(k)] = _record(k)
            store.append_record(manifest, k, manifest["done"][str(k)])
            times.append(time.perf_counter() - t0)
        t_all = time.perf_counter() - t_all
        t0 = time.perf_counter()
        read = store.read_manifest()
        t_read = time.perf_counter() - t0
        assert len(read["done"]) == n
        t0 = time.perf_counter()
        store.write_manifest(manifest)
        t_write = time.perf_counter() - t0
    first = statistics.median(times[:SAMPLE]) * 1e3
    last = statistics.median(times[-SAMPLE:]) * 1e3
    print(f"chunks recorded: {n}")
    print(f"journal append, median of the first {SAMPLE}: {first:.3f} ms")
    print(f"journal append, median of the last {SAMPLE}:  {last:.3f} ms "
          f"(ratio last/first {last / first:.2f})")
    print(f"all {n} appends: {t_all:.1f} s")
    print(f"one full manifest write at {n} chunks (the old cost of every chunk): "
          f"{t_write * 1e3:.0f} ms")
    print(f"read manifest + journal of {n} records (a resume's first step): "
          f"{t_read * 1e3:.0f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
