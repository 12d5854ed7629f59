/* arlux bench hdr: HDR fusion against OpenCV's MergeDebevec on the same input in the same process
 * (one core each), its bandwidth against the machine's, and accuracy against exposures and spacing. */
#include "arbench.h"
#include "bench_common.h"

#include "arcapture.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_SHOTS 5

static void response(ar_response *r) {
  for (int c = 0; c < 3; c++)
    for (int z = 0; z < 256; z++) r->exposure[c][z] = pow(z / 255.0, 2.2);
}

typedef struct job {
  const ar_image *const *shots;
  const double *t;
  int n;
  const ar_response *r;
  ar_image *out;
  uint8_t *mask;
} job;

static void run_ours(void *arg) {
  job *j = arg;
  ar_hdr_fuse(j->shots, j->t, j->n, j->r, NULL, j->out, j->mask, NULL);
}

static void run_ours_portable(void *arg) {
  job *j = arg;
  ar_hdr_options o = {.portable = true};
  ar_hdr_fuse(j->shots, j->t, j->n, j->r, &o, j->out, j->mask, NULL);
}

static void run_opencv(void *arg) {
  job *j = arg;
  ar_cv_merge_debevec(j->shots, j->t, j->n, (const double (*)[256])j->r->exposure, 1, j->out);
}

static int compare(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Median relative error of out against L over pixels valid in the mask. */
static double median_error(const ar_image *out, const ar_image *L, const uint8_t *mask) {
  size_t n = 0, cap = (size_t)L->width * L->height * 3;
  double *e = malloc(cap * sizeof *e);
  for (int y = 0; y < L->height; y++)
    for (int x = 0; x < L->width; x++) {
      if (mask && mask[(size_t)y * L->width + x] != AR_HDR_VALID) continue;
      const float *a = ar_image_at(out, x, y), *b = ar_image_at(L, x, y);
      for (int c = 0; c < 3; c++)
        if (b[c] > 0) e[n++] = fabs(a[c] / b[c] - 1);
    }
  qsort(e, n, sizeof *e, compare);
  double m = n ? e[n / 2] : -1;
  free(e);
  return m;
}

/* The first n_cases of the sizes and exposure counts. */
static void peer_rows(bench_out *b, const char *data, int n_cases) {
  static const int cases[3][3] = {{640, 480, 3}, {1024, 1024, 3}, {1024, 1024, 5}};
  ar_response r;
  response(&r);
  for (int k = 0; k < n_cases; k++) {
    int w = cases[k][0], h = cases[k][1], n = cases[k][2];
    ar_image L, shots[MAX_SHOTS], ours, theirs;
    if (bench_hdr_scene(data, w, h, &L)) return;
    double t[MAX_SHOTS];
    ar_rng rng;
    ar_rng_seed(&rng, 1);
    const ar_image *p[MAX_SHOTS];
    for (int i = 0; i < n; i++) {
      t[i] = pow(4, i - (n - 1) / 2.0);
      ar_image_alloc(&shots[i], AR_PIX_RGB8, w, h);
      bench_expose(&L, t[i], &rng, &shots[i]);
      p[i] = &shots[i];
    }
    ar_image_alloc(&ours, AR_PIX_RGBF, w, h);
    ar_image_alloc(&theirs, AR_PIX_RGBF, w, h);
    uint8_t *mask = malloc((size_t)w * h);
    job a = {p, t, n, &r, &ours, mask}, c = {p, t, n, &r, &theirs, NULL};
    double ms, peer, plain_ms, unused;
    double speedup = bench_median_ratio(run_ours, &a, run_opencv, &c, 9, &ms, &peer);
    double simd_gain = bench_median_ratio(run_ours, &a, run_ours_portable, &a, 9, &unused, &plain_ms);
    double err = median_error(&ours, &L, mask), peer_err = median_error(&theirs, &L, mask);
    double bytes = (double)w * h * (3.0 * n + 12 + 1), gbs = bytes / (ms * 1e-3) / 1e9;
    cJSON *row = cJSON_CreateObject();
    cJSON_AddNumberToObject(row, "width_px", w);
    cJSON_AddNumberToObject(row, "height_px", h);
    cJSON_AddNumberToObject(row, "exposures", n);
    cJSON_AddNumberToObject(row, "error", err);
    cJSON_AddNumberToObject(row, "ms", ms);
    cJSON_AddStringToObject(row, "peer", "opencv-mergedebevec");
    cJSON_AddNumberToObject(row, "peer_ms", peer);
    cJSON_AddNumberToObject(row, "peer_error", peer_err);
    cJSON_AddNumberToObject(row, "speedup", speedup);
    cJSON_AddNumberToObject(row, "portable_ms", plain_ms);
    cJSON_AddNumberToObject(row, "simd_gain", simd_gain);
    cJSON_AddNumberToObject(row, "gb_per_s", gbs);
    char text[300];
    snprintf(text, sizeof text,
             "%4dx%-4d %d exposures: ours %.2f ms (error %.2f %%), MergeDebevec %.2f ms (error %.2f %%): %.1fx; "
             "plain C kernel %.2f ms (%.1fx slower); %.2f GB/s moved",
             w, h, n, ms, 100 * err, peer, 100 * peer_err, speedup, plain_ms, simd_gain, gbs);
    bench_row(b, row, text);
    for (int i = 0; i < n; i++) ar_image_free(&shots[i]);
    ar_image_free(&ours);
    ar_image_free(&theirs);
    ar_image_free(&L);
    free(mask);
  }
}

/* Exposure count 1..5 and spacing 1..3 stops against the median error and time (512 x 256). */
static void tradeoff_rows(bench_out *b, const char *data) {
  ar_response r;
  response(&r);
  ar_image L, shots[MAX_SHOTS], out;
  if (bench_hdr_scene(data, 512, 256, &L)) return;
  ar_image_alloc(&out, AR_PIX_RGBF, 512, 256);
  for (int i = 0; i < MAX_SHOTS; i++) ar_image_alloc(&shots[i], AR_PIX_RGB8, 512, 256);
  uint8_t *mask = malloc(512 * 256);
  for (int stops = 1; stops <= 3; stops++)
    for (int n = 1; n <= MAX_SHOTS; n++) {
      double t[MAX_SHOTS];
      ar_rng rng;
      ar_rng_seed(&rng, 2);
      const ar_image *p[MAX_SHOTS];
      for (int i = 0; i < n; i++) {
        t[i] = pow(2, stops * (i - (n - 1) / 2.0));
        bench_expose(&L, t[i], &rng, &shots[i]);
        p[i] = &shots[i];
      }
      job a = {p, t, n, &r, &out, mask};
      double ms = bench_median_ms(run_ours, &a, 5);
      ar_hdr_stats st;
      ar_hdr_fuse(p, t, n, &r, NULL, &out, mask, &st);
      /* error over every pixel: a saturated or black one counts with its bound */
      double err = median_error(&out, &L, NULL);
      cJSON *row = cJSON_CreateObject();
      cJSON_AddStringToObject(row, "table", "exposures-spacing");
      cJSON_AddNumberToObject(row, "exposures", n);
      cJSON_AddNumberToObject(row, "stops", stops);
      cJSON_AddNumberToObject(row, "error", err);
      cJSON_AddNumberToObject(row, "clipped", (double)(st.saturated + st.black) / (512.0 * 256));
      cJSON_AddNumberToObject(row, "ms", ms);
      char text[200];
      snprintf(text, sizeof text, "%d exposures %d stops apart: median error %.2f %% over all pixels, %.2f %% clipped, %.2f ms",
               n, stops, 100 * err, 100.0 * (st.saturated + st.black) / (512.0 * 256), ms);
      bench_row(b, row, text);
    }
  for (int i = 0; i < MAX_SHOTS; i++) ar_image_free(&shots[i]);
  ar_image_free(&out);
  ar_image_free(&L);
  free(mask);
}

int ar_bench_hdr(const char *data, bool quick, bool json) {
  bench_out b;
  bench_begin(&b, "hdr", json);
  peer_rows(&b, data, quick ? 1 : 3);
  tradeoff_rows(&b, data);
  return bench_end(&b);
}
