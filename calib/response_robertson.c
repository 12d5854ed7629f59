/* Robertson, Borman & Stevenson (2003): the inverse response by alternating estimates over every
 * pixel of a static bracket, radiance x_j = sum w t I(z) / sum w t^2 and then I(m) = the mean of t x
 * over the samples of value m, normalised to I(128) = 1, with their Gaussian-like weights (0 at 0
 * and 255), from a linear start; stopped as OpenCV's CalibrateRobertson is (the summed change of the
 * curve under the threshold, or the step count). */
#include "calib_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* exp(-(z / 63.75 - 2)^2), shifted and scaled to 0 at 0 and 255 and 1 in the middle. */
static void robertson_weights(double w[256]) {
  double e4 = exp(4.0), scale = e4 / (e4 - 1), shift = 1 / (1 - e4);
  for (int z = 0; z < 256; z++) {
    double v = z / 63.75 - 2;
    w[z] = fmax(0, scale * exp(-v * v) + shift);
  }
}

/* Values no sample took: between their seen neighbours (geometrically), or at the ends the nearest. */
static void fill_unseen(double *I, const long *count) {
  int last = -1;
  for (int z = 0; z < 256; z++) {
    if (!count[z]) continue;
    for (int k = last + 1; k < z; k++)
      I[k] = last < 0 ? I[z] : I[last] * pow(I[z] / I[last], (double)(k - last) / (z - last));
    last = z;
  }
  for (int k = last + 1; k < 256 && last >= 0; k++) I[k] = I[last];
}

/* The least-squares non-decreasing fit of ln I over z = 1..255 with the samples of each value as
 * weights (pool adjacent violators): Robertson's curve need not increase where few samples tell. */
static void isotonic(double *I, const long *count) {
  double mean[256], weight[256];
  int start[256], blocks = 0;
  for (int z = 1; z < 256; z++) {
    double w = count[z] > 0 ? (double)count[z] : 1e-3;
    mean[blocks] = log(fmax(I[z], 1e-300)), weight[blocks] = w, start[blocks] = z, blocks++;
    while (blocks > 1 && mean[blocks - 2] > mean[blocks - 1]) {
      double wsum = weight[blocks - 2] + weight[blocks - 1];
      mean[blocks - 2] = (mean[blocks - 2] * weight[blocks - 2] + mean[blocks - 1] * weight[blocks - 1]) / wsum;
      weight[blocks - 2] = wsum, blocks--;
    }
  }
  for (int b = 0; b < blocks; b++)
    for (int z = start[b]; z < (b + 1 < blocks ? start[b + 1] : 256); z++) I[z] = exp(mean[b]);
}

typedef struct channel_job {
  const ar_image *const *images;
  const double *t;
  int n, c;
  double *x;      /* radiance per pixel */
  long count[256];
} channel_job;

/* One step: radiance from the curve, then the curve from the radiance. Returns the summed change. */
static double step(channel_job *j, const double *w, double *I) {
  int width = j->images[0]->width, height = j->images[0]->height;
  for (int y = 0; y < height; y++)
    for (int x = 0; x < width; x++) {
      double num = 0, den = 0;
      for (int i = 0; i < j->n; i++) {
        int z = ((const uint8_t *)ar_image_at(j->images[i], x, y))[j->c];
        num += w[z] * j->t[i] * I[z], den += w[z] * j->t[i] * j->t[i];
      }
      j->x[(size_t)y * width + x] = den > 0 ? num / den : -1; /* -1: no exposure saw it */
    }
  double sum[256] = {0};
  long used[256] = {0};
  for (int i = 0; i < j->n; i++)
    for (int y = 0; y < height; y++)
      for (int x = 0; x < width; x++) {
        double r = j->x[(size_t)y * width + x];
        if (r < 0) continue;
        int z = ((const uint8_t *)ar_image_at(j->images[i], x, y))[j->c];
        sum[z] += j->t[i] * r, used[z]++;
      }
  double next[256];
  for (int z = 0; z < 256; z++) next[z] = used[z] ? sum[z] / (double)used[z] : 0;
  fill_unseen(next, used);
  double middle = next[128], change = 0;
  for (int z = 0; z < 256; z++) {
    next[z] = middle > 0 ? next[z] / middle : next[z];
    change += fabs(next[z] - I[z]);
    I[z] = next[z];
  }
  memcpy(j->count, used, sizeof used);
  return change;
}

int ar_response_recover_robertson(const ar_image *const *images, const double *seconds, int n,
                                  const ar_robertson_desc *desc, double (*exposure)[256], int *steps) {
  int rc = ar_response_check_bracket(images, seconds, n);
  if (rc) return rc;
  ar_robertson_desc d = desc ? *desc : (ar_robertson_desc){0};
  int max_steps = d.max_steps > 0 ? d.max_steps : 30;
  double threshold = d.threshold > 0 ? d.threshold : 0.01;
  double w[256];
  robertson_weights(w);
  size_t pixels = (size_t)images[0]->width * images[0]->height;
  channel_job j = {.images = images, .t = seconds, .n = n, .x = malloc(pixels * sizeof(double))};
  if (!j.x) return AR_ENOMEM;
  int done = 0;
  for (int c = 0; c < 3; c++) {
    j.c = c;
    double *I = exposure[c];
    for (int z = 0; z < 256; z++) I[z] = z / 128.0;
    int k = 0;
    while (k < max_steps && step(&j, w, I) >= threshold) k++;
    if (k < max_steps) k++; /* the step that met the threshold */
    done = k > done ? k : done;
    if (!(I[128] > 0)) {
      ar_log(AR_LOG_ERROR, "response (Robertson): channel %d: no pixel was well exposed in any image", c);
      rc = AR_EINVAL;
      break;
    }
    if (d.raw) continue;
    isotonic(I, j.count);
    double middle = I[128]; /* X(128) = 1 again, then strictly increasing (the fit's ties opened by 1e-6) */
    for (int z = 0; z < 256; z++) I[z] /= middle;
    ar_response_make_increasing(I);
  }
  free(j.x);
  if (steps) *steps = done;
  return rc;
}
