#!/usr/bin/env bash
# Benchmark of `quintet flowgen` at 512x384 (docs/benchmarks-flowgen.part.md): samples per second
# including writing the EXR files, with 1 job and with all cores, median of RUNS runs, plus the
# plain numpy/scipy implementation (benches/flowgen_numpy.py) from the venv in $VENV.
#
#   VENV=/tmp/fgvenv RUNS=5 COUNT=40 bash benches/flowgen_bench.sh
set -euo pipefail
BIN=${FLOWGEN_BIN:-target-flowgen/release/examples/flowgen}
RUNS=${RUNS:-5}
COUNT=${COUNT:-40}
NUMPY_COUNT=${NUMPY_COUNT:-3}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

date -u
lscpu | grep -E '^(Model name|CPU\(s\))'
uptime

median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

for jobs in 1 $(nproc); do
  rates=()
  for run in $(seq "$RUNS"); do
    rm -rf "$OUT/set"
    line=$("$BIN" --out "$OUT/set" --count "$COUNT" --jobs "$jobs" --timings 2>&1 | grep '^timings:')
    echo "jobs $jobs run $run: $line"
    rates+=("$(sed -E 's/.* = ([0-9.]+) samples\/s.*/\1/' <<<"$line")")
  done
  echo "jobs $jobs: median $(printf '%s\n' "${rates[@]}" | median) samples/s over $RUNS runs of $COUNT samples"
done

if [ -n "${VENV:-}" ]; then
  for run in $(seq "$RUNS"); do
    rm -rf "$OUT/numpy"
    OMP_NUM_THREADS=1 "$VENV/bin/python" benches/flowgen_numpy.py --count "$NUMPY_COUNT" --out "$OUT/numpy"
  done
fi
