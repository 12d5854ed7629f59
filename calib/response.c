/* Response recovery (Debevec & Malik 1997): min over g and ln E_i of
 *   sum_ij [w(z_ij)(g(z_ij) - ln E_i - ln t_j)]^2 + lambda sum_z [w(z)(g(z-1) - 2 g(z) + g(z+1))]^2,
 * with g(128) = 0, solved per channel by SVD through the OpenCV bridge. */
#include "calib_internal.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

/* Debevec & Malik's hat, 0 at 0 and 255: clipped values say nothing of the exposure. */
static double hat(int z) { return z <= 127 ? z : 255 - z; }

/* Sample pixels: on a grid, where the middle exposure is well exposed and the neighbourhood flat,
 * then spread evenly over the middle exposure's values (*spread: the levels they span there). */
static int pick_samples(const ar_image *mid, int channel, int want, int *xs, int *ys, int *spread) {
  int w = mid->width, h = mid->height, cap = 4096, n = 0;
  int *cx = malloc(sizeof(int) * cap), *cy = malloc(sizeof(int) * cap), *cz = malloc(sizeof(int) * cap);
  *spread = 0;
  if (!cx || !cy || !cz) {
    free(cx), free(cy), free(cz);
    return 0;
  }
  int step = (int)fmax(2, sqrt((double)w * h / cap));
  for (int y = step; y < h - step && n < cap; y += step)
    for (int x = step; x < w - step && n < cap; x += step) {
      int z = ((const uint8_t *)ar_image_at(mid, x, y))[channel];
      if (z < 8 || z > 247) continue;
      int flat = 1;
      for (int dy = -1; dy <= 1; dy++)
        for (int dx = -1; dx <= 1; dx++) flat &= abs(((const uint8_t *)ar_image_at(mid, x + dx, y + dy))[channel] - z) <= 3;
      if (!flat) continue;
      cx[n] = x, cy[n] = y, cz[n] = z, n++;
    }
  /* order by value, then take evenly spaced ones: the whole range is covered */
  for (int i = 1; i < n; i++)
    for (int j = i; j > 0 && cz[j] < cz[j - 1]; j--) {
      int t = cz[j]; cz[j] = cz[j - 1]; cz[j - 1] = t;
      t = cx[j]; cx[j] = cx[j - 1]; cx[j - 1] = t;
      t = cy[j]; cy[j] = cy[j - 1]; cy[j - 1] = t;
    }
  int m = n < want ? n : want;
  *spread = n ? cz[n - 1] - cz[0] : 0;
  for (int i = 0; i < m; i++) {
    int k = (int)((double)i * (n - 1) / (m > 1 ? m - 1 : 1));
    xs[i] = cx[k], ys[i] = cy[k];
  }
  free(cx), free(cy), free(cz);
  return m;
}

/* How many distinct well-exposed levels (8..247) the samples take over all exposures: the curve is
 * known only where they fall (a grey card gives one level per exposure). */
static int levels_seen(const ar_image *const *img, int n, int c, const int *xs, const int *ys, int m) {
  bool seen[256] = {false};
  int count = 0;
  for (int j = 0; j < n; j++)
    for (int i = 0; i < m; i++) {
      int z = ((const uint8_t *)ar_image_at(img[j], xs[i], ys[i]))[c];
      if (z >= 8 && z <= 247 && !seen[z]) seen[z] = true, count++;
    }
  return count;
}

static int solve_channel(const ar_image *const *img, const double *t, int n, int c, const int *xs, const int *ys,
                         int m, double lambda, double *g) {
  int unknowns = 256 + m, rows = m * n + 254 + 1;
  double *A = calloc((size_t)rows * unknowns, sizeof *A), *b = calloc((size_t)rows, sizeof *b);
  double *x = malloc(sizeof(double) * unknowns);
  if (!A || !b || !x) {
    free(A), free(b), free(x);
    return AR_ENOMEM;
  }
  int r = 0;
  for (int i = 0; i < m; i++)
    for (int j = 0; j < n; j++, r++) {
      int z = ((const uint8_t *)ar_image_at(img[j], xs[i], ys[i]))[c];
      double w = hat(z);
      A[(size_t)r * unknowns + z] = w;
      A[(size_t)r * unknowns + 256 + i] = -w;
      b[r] = w * log(t[j]);
    }
  A[(size_t)r * unknowns + 128] = 1, b[r] = 0, r++; /* g(128) = 0 */
  for (int z = 1; z < 255; z++, r++) {
    double w = lambda * hat(z);
    A[(size_t)r * unknowns + z - 1] = w;
    A[(size_t)r * unknowns + z] = -2 * w;
    A[(size_t)r * unknowns + z + 1] = w;
  }
  int rc = ar_cv_least_squares(A, b, rows, unknowns, x);
  if (!rc) memcpy(g, x, sizeof(double) * 256);
  free(A), free(b), free(x);
  return rc;
}

/* Where the data leave the ends of the curve flat or turned back (values no sample pixel took),
 * each value is raised to just above the one before it: fusion needs X increasing in z. */
int ar_response_make_increasing(double *x) {
  int fixed = 0;
  for (int z = 129; z < 256; z++)
    if (!(x[z] > x[z - 1])) x[z] = x[z - 1] * (1 + 1e-6), fixed++;
  for (int z = 127; z >= 0; z--)
    if (!(x[z] < x[z + 1])) x[z] = x[z + 1] * (1 - 1e-6), fixed++;
  return fixed;
}

int ar_response_check_bracket(const ar_image *const *images, const double *seconds, int n) {
  if (n < 2 || !images || !seconds) {
    ar_log(AR_LOG_ERROR, "response: %d images: at least 2 exposures are needed", n);
    return AR_EINVAL;
  }
  for (int i = 0; i < n; i++) {
    if (!images[i] || images[i]->format != AR_PIX_RGB8 || images[i]->width != images[0]->width ||
        images[i]->height != images[0]->height) {
      ar_log(AR_LOG_ERROR, "response: image %d is not an 8-bit RGB image of the first one's size", i);
      return AR_EINVAL;
    }
    if (!(isfinite(seconds[i]) && seconds[i] > 0)) {
      ar_log(AR_LOG_ERROR, "response: image %d has exposure time %g s: it must be > 0", i, seconds[i]);
      return AR_EINVAL;
    }
  }
  return AR_OK;
}

int ar_response_recover(const ar_image *const *images, const double *seconds, int n, const ar_response_desc *desc,
                        double (*exposure)[256]) {
  int rc = ar_response_check_bracket(images, seconds, n);
  if (rc) return rc;
  ar_response_desc d = desc ? *desc : (ar_response_desc){0};
  int want = d.samples > 0 ? d.samples : 150;
  double lambda = d.smoothness > 0 ? d.smoothness : 30;
  int middle = 0; /* the median exposure: sample where it is well exposed */
  for (int i = 0; i < n; i++) {
    int below = 0;
    for (int j = 0; j < n; j++) below += seconds[j] < seconds[i];
    if (below == n / 2) middle = i;
  }
  int *xs = malloc(sizeof(int) * want), *ys = malloc(sizeof(int) * want);
  rc = xs && ys ? AR_OK : AR_ENOMEM;
  for (int c = 0; c < 3 && !rc; c++) {
    int spread, m = pick_samples(images[middle], c, want, xs, ys, &spread);
    int levels = m ? levels_seen(images, n, c, xs, ys, m) : 0;
    if (m < 20 || levels < 64) {
      ar_log(AR_LOG_ERROR,
             "response: channel %d: %d flat, well-exposed sample pixels in the middle exposure, taking %d distinct "
             "levels over all exposures: at least 20 taking 64 are needed (photograph a scene with both dark and "
             "bright flat areas)",
             c, m, levels);
      rc = AR_EINVAL;
      break;
    }
    double g[256];
    rc = solve_channel(images, seconds, n, c, xs, ys, m, lambda, g);
    for (int z = 0; !rc && z < 256; z++) exposure[c][z] = exp(g[z]);
    int fixed = ar_response_make_increasing(exposure[c]);
    if (fixed) ar_log(AR_LOG_WARN, "response: channel %d was not increasing at %d values; raised to increase", c, fixed);
  }
  free(xs), free(ys);
  return rc;
}
