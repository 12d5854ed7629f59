/* Benchmark output and timing. */
#include "bench_common.h"

#include "arcapture.h"
#include "arcore.h"

#include <math.h>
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
    ar_json_round_numbers(b->root);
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

static double run_ms(void (*fn)(void *), void *arg) {
  int64_t start = ar_now_ns();
  fn(arg);
  return (double)(ar_now_ns() - start) * 1e-6;
}

double bench_median_ratio(void (*ours)(void *), void *ours_arg, void (*peer)(void *), void *peer_arg, int reps,
                          double *ours_ms, double *peer_ms) {
  double a[101], b[101], ratio[101];
  if (reps > 101) reps = 101;
  for (int i = 0; i < reps; i++) {
    a[i] = run_ms(ours, ours_arg), b[i] = run_ms(peer, peer_arg);
    ratio[i] = b[i] / a[i];
  }
  qsort(a, (size_t)reps, sizeof *a, compare);
  qsort(b, (size_t)reps, sizeof *b, compare);
  qsort(ratio, (size_t)reps, sizeof *ratio, compare);
  *ours_ms = a[reps / 2], *peer_ms = b[reps / 2];
  return ratio[reps / 2];
}

/* An 8-bit exposure with shot and read noise (20000 e- full well, 4 e- read), gamma 2.2. */
void bench_expose(const ar_image *L, double t, ar_rng *rng, ar_image *out) {
  for (int y = 0; y < L->height; y++)
    for (int x = 0; x < L->width; x++) {
      const float *p = ar_image_at(L, x, y);
      uint8_t *o = ar_image_at(out, x, y);
      for (int c = 0; c < 3; c++) {
        double e = fmax(0, p[c]) * t * 20000;
        e += sqrt(e + 16) * ar_rng_normal(rng);
        o[c] = (uint8_t)lrint(255 * pow(fmin(1, fmax(0, e / 20000)), 1 / 2.2));
      }
    }
}

/* The map resampled (nearest) to w x h, scaled so its mean is a fifth of saturation at t = 1. */
int bench_hdr_scene(const char *data, int w, int h, ar_image *out) {
  char path[1024];
  snprintf(path, sizeof path, "%s/hdr_envmaps_blender_cc0/city.exr", data);
  ar_image src;
  if (ar_hdr_image_read(path, &src)) return 1;
  if (ar_image_alloc(out, AR_PIX_RGBF, w, h)) return 1;
  double sum = 0;
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      const float *s = ar_image_at(&src, x * src.width / w, y * src.height / h);
      float *d = ar_image_at(out, x, y);
      for (int c = 0; c < 3; c++) d[c] = fmaxf(0, s[c]), sum += d[c];
    }
  double scale = 0.2 / (sum / (3.0 * w * h));
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w * 3; x++) ((float *)ar_image_at(out, 0, y))[x] *= (float)scale;
  ar_image_free(&src);
  return 0;
}

