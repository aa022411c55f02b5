/* What the VM's drift slows (docs/benchmarks.md, tenth round): one probe per run, one thread.
 *
 *   chain  one chain of 4e8 dependent 64-bit multiply-adds (latency-bound)
 *   wide   8 independent such chains of 2e8 each, all in registers (throughput-bound)
 *   l1     read-modify-write sweeps over 16 KiB (L1-resident)
 *   N      the same sweeps over N MiB, 8e8 values in all
 *
 *   gcc -O2 -o /tmp/core_probe benches/core_probe.c && /tmp/core_probe wide
 *
 * Prints the probe's name and its seconds; the parity of its result is printed only so that
 * the compiler keeps the work. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

static const uint64_t MUL = 6364136223846793005ULL;

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: %s chain|wide|l1|MIB\n", argv[0]);
    return 2;
  }
  const char *probe = argv[1];
  double start = now();
  uint64_t result = 0;
  if (!strcmp(probe, "chain")) {
    uint64_t x = 1;
    for (long i = 0; i < 400000000L; i++) x = x * MUL + 1;
    result = x;
  } else if (!strcmp(probe, "wide")) {
    uint64_t a[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    for (long i = 0; i < 200000000L; i++)
      for (int k = 0; k < 8; k++) a[k] = a[k] * MUL + k;
    for (int k = 0; k < 8; k++) result += a[k];
  } else {
    long n = !strcmp(probe, "l1") ? 4096 : atol(probe) * 1024 * 1024 / 4;
    if (n <= 0) {
      fprintf(stderr, "%s: not a probe or a size in MiB\n", probe);
      return 2;
    }
    uint32_t *b = calloc(n, 4);
    if (!b) {
      fprintf(stderr, "%ld MiB: out of memory\n", n * 4 / 1024 / 1024);
      return 1;
    }
    long reps = !strcmp(probe, "l1") ? 1000000 : (long)(800e6 / n);
    for (long r = 0; r < reps; r++)
      for (long i = 0; i < n; i++) b[i] = b[i] * 3 + (uint32_t)i;
    result = b[7];
    free(b);
  }
  printf("%s %.3f s (%d)\n", probe, now() - start, (int)(result & 1));
  return 0;
}
