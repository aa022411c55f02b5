# Helpers that the flowgen benchmark scripts source.

# The median of the numbers on stdin, one per line.
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

# The samples per second of flowgen's `timings:` line on stdin.
rate() { sed -E 's/.* = ([0-9.]+) samples\/s.*/\1/'; }

# CPU (user + system) milliseconds per sample from the `%U %S` that bash's `time` wrote into
# file $2 (TIMEFORMAT='%U %S'), for a run of $1 samples.
cpu_ms() { awk -v n="$1" '{printf "%.0f", ($1 + $2) * 1000 / n}' "$2"; }
