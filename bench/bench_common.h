/* Internal to bench: rows, timing, the machine's name. */
#ifndef AR_BENCH_COMMON_H
#define AR_BENCH_COMMON_H

#include <cJSON.h>
#include <stdbool.h>

typedef struct bench_out {
  bool json;
  cJSON *root, *rows;
} bench_out;

void bench_begin(bench_out *b, const char *name, bool json);
/* Adds a row (a cJSON object the caller filled); printed at once as text unless json. */
void bench_row(bench_out *b, cJSON *row, const char *text);
int bench_end(bench_out *b);
/* Median of the durations (ms) of reps calls. */
double bench_median_ms(void (*fn)(void *), void *arg, int reps);
#endif
