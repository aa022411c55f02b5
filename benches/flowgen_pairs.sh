#!/usr/bin/env bash
# Alternating runs of two flowgen builds (docs/benchmarks.md): on a machine whose speed drifts,
# pairs run back to back compare better than sessions. Per run: samples/s and CPU (user +
# system) ms per sample, with both cores and EXR files at 512x384 (or the stream to /dev/null
# with STREAM=1, or read by the Python package's stream reader with STREAM=python and
# PYTHON=a python with numpy; the CPU time then includes the reader's); then the medians and
# how many pairs the second build won. Use an even number of pairs.
#
#   BEFORE=/tmp/flowgen-before AFTER=target-flowgen/release/examples/flowgen PAIRS=8 COUNT=90 \
#     bash benches/flowgen_pairs.sh
#
# Each run writes a new directory, and all of them are deleted only at the end: deleting a
# run's files just before the next run would hand that run the freed page-cache memory,
# which on this VM makes its writes several times cheaper than in a long run, where the
# earlier files are still cached.
set -euo pipefail
: "${BEFORE:?the first build (path of a flowgen binary)}"
AFTER=${AFTER:-target-flowgen/release/examples/flowgen}
PAIRS=${PAIRS:-8}
COUNT=${COUNT:-90}
JOBS=${JOBS:-$(nproc)}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

# Reads every sample of the stream on stdin as a training job's FlowgenStream does.
READER="import sys; sys.path.insert(0, 'python')
from quintet.flowgen_stream import read_header, read_samples
f = sys.stdin.buffer
for _ in read_samples(f, read_header(f)): pass"

date -u
TIMEFORMAT='%U %S'
source "$(dirname "$0")/stats.sh"
run() {
  if [ "${STREAM:-}" = python ]; then
    { time "$1" --stream --count "$COUNT" --jobs "$JOBS" --timings 2>"$OUT/log" | "${PYTHON:?a python with numpy}" -c "$READER"; } 2>"$OUT/time"
  elif [ -n "${STREAM:-}" ]; then
    { time "$1" --stream --count "$COUNT" --jobs "$JOBS" --timings 2>"$OUT/log" >/dev/null; } 2>"$OUT/time"
  else
    { time "$1" --out "$(mktemp -d "$OUT/set-XXXX")" --count "$COUNT" --jobs "$JOBS" --timings 2>"$OUT/log"; } 2>"$OUT/time"
  fi
  echo "$(grep '^timings:' "$OUT/log" | rate) $(cpu_ms "$COUNT" "$OUT/time")"
}
: >"$OUT/pairs"
# The first run of a pair was the faster one by about 9 % with identical builds (the second
# starts while the first one's files are still being written back), so the builds take turns
# at going first.
for pair in $(seq "$PAIRS"); do
  if [ $((pair % 2)) = 1 ]; then
    read -r rate_before cpu_before < <(run "$BEFORE")
    read -r rate_after cpu_after < <(run "$AFTER")
    first=before
  else
    read -r rate_after cpu_after < <(run "$AFTER")
    read -r rate_before cpu_before < <(run "$BEFORE")
    first=after
  fi
  echo "pair $pair ($first first): before $rate_before samples/s ($cpu_before ms CPU), after $rate_after samples/s ($cpu_after ms CPU)"
  echo "$rate_before $cpu_before $rate_after $cpu_after" >>"$OUT/pairs"
done
echo "before: median $(cut -d' ' -f1 "$OUT/pairs" | median) samples/s, $(cut -d' ' -f2 "$OUT/pairs" | median) ms CPU per sample"
echo "after:  median $(cut -d' ' -f3 "$OUT/pairs" | median) samples/s, $(cut -d' ' -f4 "$OUT/pairs" | median) ms CPU per sample"
echo "after faster in $(awk '$3 > $1' "$OUT/pairs" | wc -l) of $PAIRS pairs"
