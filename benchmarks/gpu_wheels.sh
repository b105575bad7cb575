#!/usr/bin/env bash
# Prepare issue 23 item 7's GPU check (benchmarks/gpu_check.py) for the device machine.
#
#     bash benchmarks/gpu_wheels.sh
#
# The device machine reaches no package registry; its Python (3.12) has numpy, pandas,
# pyarrow, scipy, matplotlib, numba, tqdm and typer, not Taichi. This downloads Taichi's wheel
# for that Python, its one missing dependency (dill) and this tree's own wheel into
# .gpu-wheels/ (ignored by git,
# about 57 MB: the working tree that travels may hold 64 MiB) and prints the command to give
# the device tool's `run`, with carry [".gpu-wheels"]. The check itself takes about a minute
# plus the throughput runs (1e6 members at T = 200: 2e10 member-steps).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p .gpu-wheels
python -m pip download --no-deps --only-binary=:all: --python-version 3.12 \
    --platform manylinux_2_27_x86_64 -d .gpu-wheels taichi==1.7.4 dill
rm -f .gpu-wheels/delaymap-*.whl
python -m pip wheel --no-deps -w .gpu-wheels .  # this tree, pure Python
ls -l .gpu-wheels
cat <<'EOF'
device command (run, carry [".gpu-wheels"], timeout_s 540):
python3 -m pip install -q --no-index --no-deps --target /tmp/pk .gpu-wheels/*.whl && PYTHONPATH=/tmp/pk python3 benchmarks/gpu_check.py --arch cuda | tee $OUT/gpu_check.txt
EOF
