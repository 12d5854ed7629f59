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
/* Ours against a peer, run in turns (ours, peer, ours, ...) reps times each, so that a slow spell of
 * the machine hits both: the median of the per-turn ratios peer / ours, and each one's median ms. */
double bench_median_ratio(void (*ours)(void *), void *ours_arg, void (*peer)(void *), void *peer_arg, int reps,
                          double *ours_ms, double *peer_ms);
/* An 8-bit exposure of the radiance L for t seconds with shot and read noise (20000 e- full well,
 * 4 e- read), gamma 2.2. */
struct ar_image;
struct ar_rng;
void bench_expose(const struct ar_image *L, double t, struct ar_rng *rng, struct ar_image *out);
/* DIR/hdr_envmaps_blender_cc0/city.exr resampled (nearest) to w x h, scaled so its mean is a fifth
 * of saturation at t = 1; nonzero when the map cannot be read. */
int bench_hdr_scene(const char *data, int w, int h, struct ar_image *out);
#endif
