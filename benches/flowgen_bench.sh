#!/usr/bin/env bash
# Benchmark of `quintet flowgen` at 512x384 (docs/benchmarks.md): samples per second
# including writing the EXR files, with 1 job and with all cores, median of RUNS runs, plus the
# plain numpy/scipy implementation (benches/flowgen_numpy.py) from the venv in $VENV. Each run
# also reports the CPU time (user + sys) per sample, which other load on the machine disturbs
# less than the wall time.
#
#   VENV=/tmp/fgvenv RUNS=5 COUNT=40 bash benches/flowgen_bench.sh
#
# Each run writes a new directory, all deleted at the end (see benches/flowgen_pairs.sh).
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

source "$(dirname "$0")/stats.sh"

TIMEFORMAT='%U %S'
for jobs in 1 $(nproc); do
  rates=() cpus=()
  for run in $(seq "$RUNS"); do
    { time "$BIN" --out "$(mktemp -d "$OUT/set-XXXX")" --count "$COUNT" --jobs "$jobs" --timings 2>"$OUT/log"; } 2>"$OUT/time"
    line=$(grep '^timings:' "$OUT/log")
    cpu=$(cpu_ms "$COUNT" "$OUT/time")
    echo "jobs $jobs run $run: $line; CPU $cpu ms/sample; load $(cut -d' ' -f1 /proc/loadavg)"
    rates+=("$(rate <<<"$line")")
    cpus+=("$cpu")
  done
  echo "jobs $jobs: median $(printf '%s\n' "${rates[@]}" | median) samples/s, median CPU $(printf '%s\n' "${cpus[@]}" | median) ms/sample, over $RUNS runs of $COUNT samples"
done

# The stream path (no EXR encoding or files), all cores, to /dev/null.
rates=()
for run in $(seq "$RUNS"); do
  line=$("$BIN" --stream --count "$COUNT" --timings 2>&1 >/dev/null | grep '^timings:')
  echo "stream run $run: $line"
  rates+=("$(rate <<<"$line")")
done
echo "stream: median $(printf '%s\n' "${rates[@]}" | median) samples/s over $RUNS runs of $COUNT samples"

if [ -n "${VENV:-}" ]; then
  for run in $(seq "$RUNS"); do
    rm -rf "$OUT/numpy"
    OMP_NUM_THREADS=1 "$VENV/bin/python" benches/flowgen_numpy.py --count "$NUMPY_COUNT" --out "$OUT/numpy"
  done
fi
