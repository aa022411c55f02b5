#!/usr/bin/env bash
# flowgen's speed across the VM's phases (docs/benchmarks.md, eleventh round): BLOCKS blocks,
# GAP seconds apart. Each block times the throughput-bound `wide` probe of
# benches/core_probe.c (about 0.8 s when the VM is calm, up to 1.7 s in its slow phases), runs
# a benchmark session (benches/flowgen_bench.sh with RUNS runs of COUNT samples), then LONG runs
# of LONG_COUNT samples with both cores and files. Ends with the median of every block's
# both-core figures, so one number covers the phases that the blocks met.
#
#   FLOWGEN_BIN=target-flowgen/release/examples/flowgen BLOCKS=6 GAP=960 bash benches/flowgen_drift.sh
#
# Nothing else should run meanwhile, compiles included.
set -euo pipefail
BIN=${FLOWGEN_BIN:-target-flowgen/release/examples/flowgen}
BLOCKS=${BLOCKS:-3}
GAP=${GAP:-600}
LONG=${LONG:-4}
LONG_COUNT=${LONG_COUNT:-720}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
gcc -O2 -o "$OUT/core_probe" "$(dirname "$0")/core_probe.c"

source "$(dirname "$0")/stats.sh"

sessions=() longs=()
for block in $(seq "$BLOCKS"); do
  echo "=== block $block at $(date -u +%H:%M:%S) UTC; probe: $("$OUT/core_probe" wide)"
  sync
  FLOWGEN_BIN=$BIN RUNS=${RUNS:-3} COUNT=${COUNT:-90} bash "$(dirname "$0")/flowgen_bench.sh" | tee "$OUT/session" |
    grep -E '^(jobs [0-9]+|stream):'
  sessions+=("$(grep "^jobs $(nproc):" "$OUT/session" | sed -E 's/.*median ([0-9.]+) samples.*/\1/')")
  for run in $(seq "$LONG"); do
    sync
    line=$("$BIN" --out "$OUT/long" --count "$LONG_COUNT" --timings 2>&1 | grep '^timings:')
    rm -rf "$OUT/long"
    longs+=("$(rate <<<"$line")")
    echo "long run $run: ${longs[-1]} samples/s"
  done
  [ "$block" -lt "$BLOCKS" ] && sleep "$GAP"
done
echo "all blocks: sessions' both-core medians $(printf '%s ' "${sessions[@]}")-> median $(printf '%s\n' "${sessions[@]}" | median);" \
  "long runs median $(printf '%s\n' "${longs[@]}" | median) samples/s over ${#longs[@]} runs of $LONG_COUNT"
