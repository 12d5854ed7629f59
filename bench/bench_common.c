/* Benchmark output and timing. */
#include "bench_common.h"

#include "arcore.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void machine_name(char *out, size_t size) {
  snprintf(out, size, "unknown CPU");
  FILE *f = fopen("/proc/cpuinfo", "r");
  char line[256];
  while (f && fgets(line, sizeof line, f))
    if (strncmp(line, "model name", 10) == 0 && strchr(line, ':')) {
      snprintf(out, size, "%s", strchr(line, ':') + 2);
      out[strcspn(out, "\n")] = 0;
      break;
    }
  if (f) fclose(f);
  size_t n = strlen(out);
  snprintf(out + n, size - n, ", %ld cores", sysconf(_SC_NPROCESSORS_ONLN));
}

void bench_begin(bench_out *b, const char *name, bool json) {
  b->json = json;
  b->root = cJSON_CreateObject();
  char machine[256];
  machine_name(machine, sizeof machine);
  cJSON_AddStringToObject(b->root, "bench", name);
  cJSON_AddStringToObject(b->root, "machine", machine);
  b->rows = cJSON_AddArrayToObject(b->root, "rows");
  if (!json) printf("bench %s on %s\n", name, machine);
}

void bench_row(bench_out *b, cJSON *row, const char *text) {
  cJSON_AddItemToArray(b->rows, row);
  if (!b->json && text) printf("%s\n", text);
  fflush(stdout);
}

int bench_end(bench_out *b) {
  if (b->json) {
    char *text = cJSON_Print(b->root);
    if (text) puts(text);
    free(text);
  }
  cJSON_Delete(b->root);
  return 0;
}

static int compare(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

double bench_median_ms(void (*fn)(void *), void *arg, int reps) {
  double t[101];
  if (reps > 101) reps = 101;
  for (int i = 0; i < reps; i++) {
    int64_t start = ar_now_ns();
    fn(arg);
    t[i] = (double)(ar_now_ns() - start) * 1e-6;
  }
  qsort(t, (size_t)reps, sizeof *t, compare);
  return t[reps / 2];
}
