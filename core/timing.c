/* Per-stage timing: mean and maximum over all samples, p50 and p95 over a ring of recent ones. */
#include "arcore.h"

#include <stdlib.h>
#include <stdio.h>
#include <string.h>

typedef struct stage {
  char name[48];
  uint64_t count;
  double sum_ms, max_ms;
  float ring_ms[AR_TIMING_RING];
} stage;

struct ar_timing {
  int n_stages;
  stage stages[AR_TIMING_MAX_STAGES];
};

int ar_timing_create(ar_timing **out) {
  *out = calloc(1, sizeof **out);
  return *out ? AR_OK : AR_ENOMEM;
}

void ar_timing_destroy(ar_timing *t) { free(t); }

static stage *find_or_add(ar_timing *t, const char *name) {
  for (int i = 0; i < t->n_stages; i++)
    if (strcmp(t->stages[i].name, name) == 0) return &t->stages[i];
  if (t->n_stages == AR_TIMING_MAX_STAGES) return NULL;
  stage *s = &t->stages[t->n_stages++];
  snprintf(s->name, sizeof s->name, "%s", name);
  return s;
}

int ar_timing_add(ar_timing *t, const char *name, int64_t duration_ns) {
  if (!t || !name || duration_ns < 0) return AR_EINVAL;
  stage *s = find_or_add(t, name);
  if (!s) return AR_ERANGE;
  double ms = (double)duration_ns * 1e-6;
  s->ring_ms[s->count % AR_TIMING_RING] = (float)ms;
  s->count++;
  s->sum_ms += ms;
  if (ms > s->max_ms) s->max_ms = ms;
  return AR_OK;
}

int ar_timing_stage_count(const ar_timing *t) { return t ? t->n_stages : 0; }

static int compare_float(const void *a, const void *b) {
  float x = *(const float *)a, y = *(const float *)b;
  return (x > y) - (x < y);
}

/* Nearest-rank percentile of a sorted array. */
static double percentile(const float *sorted, int n, double p) {
  int rank = (int)(p * n + 0.999999);
  if (rank < 1) rank = 1;
  if (rank > n) rank = n;
  return sorted[rank - 1];
}

int ar_timing_stats(const ar_timing *t, int i, ar_stage_stats *out) {
  memset(out, 0, sizeof *out);
  if (!t || i < 0 || i >= t->n_stages) return AR_EINVAL;
  const stage *s = &t->stages[i];
  out->name = s->name;
  out->count = s->count;
  if (s->count == 0) return AR_OK;
  int n = s->count < AR_TIMING_RING ? (int)s->count : AR_TIMING_RING;
  float sorted[AR_TIMING_RING];
  memcpy(sorted, s->ring_ms, (size_t)n * sizeof *sorted);
  qsort(sorted, (size_t)n, sizeof *sorted, compare_float);
  out->mean_ms = s->sum_ms / (double)s->count;
  out->p50_ms = percentile(sorted, n, 0.50);
  out->p95_ms = percentile(sorted, n, 0.95);
  out->max_ms = s->max_ms;
  return AR_OK;
}
