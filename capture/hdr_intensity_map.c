/* What each exposure should show where the reference shows z: the intensity mapping function from the
 * reference to that image (Grossberg & Nayar 2003), measured from the two images themselves, so that
 * the motion test holds whatever the response curve's and the stated exposure times' errors are (a
 * static bracket through a misfit response, or a still camera's nominal 1/1000 s for 1/1024 s, would
 * otherwise disagree with the reference everywhere and be called motion).
 *
 * For each image and channel: a joint histogram of (reference value in 64 bins, image value), the
 * median image value per bin (robust: a moving thing is a minority of the pixels at any one reference
 * level), made monotone by pooling adjacent violators, and turned into a gain on the response's own
 * prediction X(z_ref) / t_ref, interpolated between the bins (constant past the last ones). Where the map
 * climbs steeply (a reference on its response's shoulder says little about the radiance) the allowed
 * disagreement grows with it. Bins with too few samples
 * leave both to their neighbours; an image with none keeps the response's prediction (gain 1) and the
 * plain tolerance. */
#include "hdr_fusion_internal.h"

#include <math.h>
#include <assert.h>
#include <stdbool.h>
#include <string.h>

#define REF_BINS 64          /* reference values 4 to a bin */
#define MIN_BIN_SAMPLES 16   /* fewer: the bin says nothing */
#define MAX_SAMPLED 65536    /* pixels looked at, on a regular grid */

typedef struct knots {
  int n;
  float z_ref[REF_BINS], z_img[REF_BINS], weight[REF_BINS];
} knots;

/* The value below which a share of a bin's samples lie. */
static int bin_quantile(const uint32_t *bin, uint32_t total, double share) {
  uint32_t seen = 0;
  int z = 0;
  while (z < 255 && (double)(seen += bin[z]) < share * total) z++;
  return z;
}

/* X at a fractional value, linearly between the response's values. */
static float response_at(const float *x, float z) {
  if (z <= 0) return x[0];
  if (z >= 255) return x[255];
  int lo = (int)z;
  return x[lo] + (z - (float)lo) * (x[lo + 1] - x[lo]);
}

/* The median image value of each reference bin with enough samples. */
static void bin_medians(const ar_image *ref, const ar_image *img, int c, int step, knots *kn) {
  static_assert(REF_BINS * 256 * sizeof(uint32_t) <= 65536, "the joint histogram lives on the stack");
  uint32_t joint[REF_BINS][256];
  double ref_sum[REF_BINS] = {0};
  memset(joint, 0, sizeof joint);
  for (int y = step / 2; y < ref->height; y += step) {
    const uint8_t *zr = ar_image_at(ref, 0, y), *zi = ar_image_at(img, 0, y);
    for (int x = step / 2; x < ref->width; x += step) {
      int r = zr[3 * x + c];
      if (r == 0 || r == 255) continue; /* a clipped reference rejects nothing: no knot needed there */
      joint[r >> 2][zi[3 * x + c]]++;
      ref_sum[r >> 2] += r;
    }
  }
  kn->n = 0;
  for (int b = 0; b < REF_BINS; b++) {
    uint32_t total = 0;
    for (int z = 0; z < 256; z++) total += joint[b][z];
    if (total < MIN_BIN_SAMPLES) continue;
    int z = bin_quantile(joint[b], total, 0.5);
    if (z == 0 || z == 255) continue; /* the image is clipped there: its samples weigh nothing */
    int j = kn->n++;
    kn->z_ref[j] = (float)(ref_sum[b] / total), kn->z_img[j] = (float)z, kn->weight[j] = (float)total;
  }
}

/* Pool adjacent violators: the weighted least-squares non-decreasing fit of z_img, in place. */
static void make_monotone(knots *kn) {
  float value[REF_BINS], weight[REF_BINS];
  int size[REF_BINS], blocks = 0;
  for (int i = 0; i < kn->n; i++) {
    value[blocks] = kn->z_img[i], weight[blocks] = kn->weight[i], size[blocks] = 1, blocks++;
    while (blocks > 1 && value[blocks - 2] > value[blocks - 1]) {
      float w = weight[blocks - 2] + weight[blocks - 1];
      value[blocks - 2] = (value[blocks - 2] * weight[blocks - 2] + value[blocks - 1] * weight[blocks - 1]) / w;
      weight[blocks - 2] = w, size[blocks - 2] += size[blocks - 1], blocks--;
    }
  }
  for (int b = 0, i = 0; b < blocks; b++)
    for (int s = 0; s < size[b]; s++) kn->z_img[i++] = value[b];
}

/* A quantity known at the knots, at reference value z: linear between knots, constant past the ends. */
static float at_knots(const knots *kn, const float *value, float z) {
  if (kn->n == 1 || z <= kn->z_ref[0]) return value[0];
  int j = 0;
  while (j + 1 < kn->n && kn->z_ref[j + 1] <= z) j++;
  if (j + 1 == kn->n) return value[j];
  float f = (z - kn->z_ref[j]) / (kn->z_ref[j + 1] - kn->z_ref[j]);
  return value[j] + f * (value[j + 1] - value[j]);
}

/* The expected X / t of image i at every reference value of channel c, and how far from it a static
 * pixel may be: the tolerance, the reference's slack, and how steeply the map climbs there (the change
 * of X to the neighbouring bins' medians, as a share: where the reference sits on its response's
 * shoulder, a few of its values span a wide range of the image's; medians, so a moving minority does
 * not widen it). */
#define MAX_SPREAD 16.0f
static void expected_channel(hdr_linear *k, const knots *kn, int i, int c) {
  const float *x = k->x + c * 256;
  float *expect = k->expect[i] + c * 256, *allow = k->allow[i] + c * 256;
  float log_gain[REF_BINS], spread[REF_BINS];
  for (int j = 0; j < kn->n; j++) {
    float from_response = response_at(x, kn->z_ref[j]) * k->inv_t[k->reference];
    float mid = response_at(x, kn->z_img[j]), from_image = mid * k->inv_t[i];
    log_gain[j] = from_response > 0 && from_image > 0 ? logf(from_image / from_response) : 0;
    spread[j] = 0;
    for (int nb = j - 1; nb <= j + 1; nb += 2)
      if (nb >= 0 && nb < kn->n && mid > 0) spread[j] = fmaxf(spread[j], fabsf(response_at(x, kn->z_img[nb]) / mid - 1));
    spread[j] = fminf(MAX_SPREAD, spread[j]);
  }
  for (int z = 0; z < 256; z++) {
    float g = kn->n ? expf(at_knots(kn, log_gain, (float)z)) : 1, s = kn->n ? at_knots(kn, spread, (float)z) : 0;
    expect[z] = x[z] * k->inv_t[k->reference] * g;
    /* a reference at most HDR_SLACK_LEVELS from clipping may be a clipped one: it rejects nothing */
    bool near_clipping = z <= HDR_SLACK_LEVELS || z >= 255 - HDR_SLACK_LEVELS;
    allow[z] = near_clipping ? INFINITY : expect[z] * (k->tolerance + hdr_slack(k, z) + s);
  }
}

void hdr_expected_values(hdr_linear *k, const ar_image *const *images) {
  const ar_image *ref = images[k->reference];
  long pixels = (long)ref->width * ref->height;
  int step = 1;
  while (pixels / ((long)step * step) > MAX_SAMPLED) step++;
  for (int i = 0; i < k->n; i++)
    for (int c = 0; c < 3; c++) {
      if (i == k->reference) { /* the reference expects itself */
        for (int z = 0; z < 256; z++) k->expect[i][c * 256 + z] = k->x[c * 256 + z] * k->inv_t[i], k->allow[i][c * 256 + z] = 0; /* its own samples are what it expects */
        continue;
      }
      knots kn;
      bin_medians(ref, images[i], c, step, &kn);
      make_monotone(&kn);
      expected_channel(k, &kn, i, c);
    }
}
