/* HDR fusion: Debevec & Malik (1997) merge of bracketed 8-bit images through the inverse response,
 * with hat weights exactly zero at 0 and 255, motion rejected against a reference exposure, and the
 * pixels no exposure saw well (saturated, black) given bounds and flagged. */
#include "hdr_fusion_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_IMAGES HDR_MAX_IMAGES

int ar_response_load(const char *path, ar_response *out) {
  memset(out, 0, sizeof *out);
  FILE *f;
  int open_rc = ar_input_open(path, AR_INPUT_TEXT_MAX_BYTES, &f);
  if (open_rc) {
    if (open_rc == AR_ENOENT) ar_log(AR_LOG_ERROR, "%s: cannot be opened", path);
    return open_rc;
  }
  char line[512];
  int number = 0, seen = 0, rc = AR_OK;
  bool have[256] = {false};
  while (fgets(line, sizeof line, f) && !rc) {
    number++;
    if (line[0] == '#' || line[0] == '\n') continue;
    int z;
    double r, g, b;
    if (sscanf(line, "%d,%lf,%lf,%lf", &z, &r, &g, &b) != 4 || z < 0 || z > 255 || have[z] ||
        !isfinite(r) || !isfinite(g) || !isfinite(b) || r < 0 || g < 0 || b < 0) {
      ar_log(AR_LOG_ERROR, "%s:%d: not 'value,r,g,b' with a new value 0..255 and finite X >= 0", path, number);
      rc = AR_EFORMAT;
      break;
    }
    have[z] = true, seen++;
    out->exposure[0][z] = r, out->exposure[1][z] = g, out->exposure[2][z] = b;
  }
  fclose(f);
  if (!rc && seen != 256) {
    ar_log(AR_LOG_ERROR, "%s: has %d of the 256 values", path, seen);
    rc = AR_EFORMAT;
  }
  for (int c = 0; c < 3 && !rc; c++)
    for (int z = 1; z < 256; z++)
      if (!(out->exposure[c][z] > out->exposure[c][z - 1])) {
        ar_log(AR_LOG_ERROR, "%s: the response is not increasing at value %d", path, z);
        rc = AR_EFORMAT;
        break;
      }
  return rc;
}

int ar_response_save(const char *path, const ar_response *response, const char *note) {
  FILE *f = fopen(path, "w");
  if (!f) {
    ar_log(AR_LOG_ERROR, "%s: cannot be created", path);
    return AR_EIO;
  }
  if (note) fprintf(f, "# %s\n", note);
  fprintf(f, "#value,r,g,b\n");
  for (int z = 0; z < 256; z++)
    fprintf(f, "%d,%.9g,%.9g,%.9g\n", z, response->exposure[0][z], response->exposure[1][z], response->exposure[2][z]);
  if (ferror(f) | (fclose(f) != 0)) {
    ar_log(AR_LOG_ERROR, "%s: cannot be written in full", path);
    return AR_EIO;
  }
  return AR_OK;
}

void ar_response_gamma(ar_response *out, double gamma) {
  for (int c = 0; c < 3; c++)
    for (int z = 0; z < 256; z++) out->exposure[c][z] = pow(z / 255.0, gamma);
}

/* Debevec & Malik's hat: w(z) = z for z <= 127, 255 - z above; exactly 0 at 0 and 255. */
static double hat(int z) { return z <= 127 ? z : 255 - z; }

static int check_inputs(const ar_image *const *images, const double *t, int n, const ar_image *radiance) {
  if (n < 1 || n > MAX_IMAGES) {
    ar_log(AR_LOG_ERROR, "fusion: %d images (1 to %d can be fused)", n, MAX_IMAGES);
    return AR_EINVAL;
  }
  if (!radiance || radiance->format != AR_PIX_RGBF) return AR_EINVAL;
  for (int i = 0; i < n; i++) {
    if (!images[i] || images[i]->format != AR_PIX_RGB8 || images[i]->width != radiance->width ||
        images[i]->height != radiance->height) {
      ar_log(AR_LOG_ERROR, "fusion: image %d is not RGB8 of the output's size %dx%d", i, radiance->width, radiance->height);
      return AR_EINVAL;
    }
    if (!(isfinite(t[i]) && t[i] > 0)) {
      ar_log(AR_LOG_ERROR, "fusion: image %d's exposure time %g s is not finite and > 0", i, t[i]);
      return AR_EINVAL;
    }
    for (int j = 0; j < i; j++)
      if (t[j] == t[i]) {
        ar_log(AR_LOG_ERROR, "fusion: images %d and %d have the same exposure time %g s", j, i, t[i]);
        return AR_EINVAL;
      }
  }
  return AR_OK;
}

/* The reference: the image with the most well-exposed values (every 7th value of every 16th row). */
static int pick_reference(const ar_image *const *images, int n) {
  int best = 0;
  long best_count = -1;
  for (int i = 0; i < n; i++) {
    long count = 0;
    for (int y = 0; y < images[i]->height; y += 16) {
      const uint8_t *row = ar_image_at(images[i], 0, y);
      for (int x = 0; x < images[i]->width * 3; x += 7) count += row[x] > 20 && row[x] < 235;
    }
    if (count > best_count) best_count = count, best = i;
  }
  return best;
}

typedef struct tables {
  double logx[3][256];
  int shortest, longest, n;
  double log_t[MAX_IMAGES], inv_t[MAX_IMAGES];
} tables;

/* One channel of one pixel. Returns its HDR_SAMPLE_ code. */
static int fuse_value_log(const tables *tb, const hdr_linear *k, const ar_response *r, int c, const uint8_t *z, int ref,
                          float *out) {
  double sw = 0, sum = 0;
  bool ghost = false;
  for (int i = 0; i < tb->n; i++) {
    double w = hat(z[i]);
    if (w == 0) continue;
    double x = r->exposure[c][z[i]] * tb->inv_t[i], expected = k->expect[i][c * 256 + z[ref]];
    double limit = k->allow[i][c * 256 + z[ref]] + x * hdr_slack(k, z[i]); /* as the linear path's */
    if (i != ref && fabs(x - expected) > limit) {
      ghost = true; /* this exposure saw something else: motion */
      continue;
    }
    sw += w;
    sum += w * (tb->logx[c][z[i]] - tb->log_t[i]);
  }
  if (sw > 0) {
    *out = (float)exp(sum / sw);
    return ghost ? HDR_SAMPLE_GHOST : HDR_SAMPLE_VALID;
  }
  if (z[tb->shortest] == 255) { /* too bright for every exposure: at least this */
    *out = (float)(r->exposure[c][254] * tb->inv_t[tb->shortest]);
    return HDR_SAMPLE_SATURATED;
  }
  *out = (float)(r->exposure[c][1] * tb->inv_t[tb->longest] * 0.5); /* below one step of the longest */
  return HDR_SAMPLE_BLACK;
}

/* A pixel's class from its three samples' codes (2 bits each): the first channel no exposure saw
 * decides; then motion; else valid. */
static int pixel_class(int c0, int c1, int c2) {
  int codes[3] = {c0, c1, c2};
  for (int c = 0; c < 3; c++)
    if (codes[c] >= HDR_SAMPLE_SATURATED) return codes[c] == HDR_SAMPLE_SATURATED ? AR_HDR_SATURATED : AR_HDR_BLACK;
  return c0 == HDR_SAMPLE_GHOST || c1 == HDR_SAMPLE_GHOST || c2 == HDR_SAMPLE_GHOST ? AR_HDR_GHOST : AR_HDR_VALID;
}

/* For each 6-bit triple of codes: the class, and a count of 1 in the class's 16-bit field. */
typedef struct class_tables {
  uint8_t class_of[64];
  uint64_t count_of[64];
} class_tables;

static void class_tables_init(class_tables *t) {
  for (int i = 0; i < 64; i++) {
    t->class_of[i] = (uint8_t)pixel_class(i & 3, (i >> 2) & 3, i >> 4);
    t->count_of[i] = (uint64_t)1 << 16 * (t->class_of[i] - 1);
  }
}

/* One row in the linear domain, in stretches of HDR_CHUNK_PIXELS (the codes live on the stack);
 * the classes counted four at once in 16-bit fields of one word (a stretch has < 65536 pixels). */
static void fuse_row_linear(const hdr_linear *k, const class_tables *ct, const uint8_t *const *rows, int width,
                            bool portable, float *out, uint8_t *mask, long count[5]) {
  uint8_t codes[3 * HDR_CHUNK_PIXELS + 1];
  for (int x0 = 0; x0 < width; x0 += HDR_CHUNK_PIXELS) {
    int pixels = width - x0 < HDR_CHUNK_PIXELS ? width - x0 : HDR_CHUNK_PIXELS;
    const uint8_t *part[HDR_MAX_IMAGES];
    for (int i = 0; i < k->n; i++) part[i] = rows[i] + 3 * x0;
    hdr_fuse_samples(k, part, pixels, portable, out + 3 * x0, codes);
    codes[3 * pixels] = 0; /* the byte past the last pixel's codes, read with them below */
    uint64_t fields = 0;
    for (int x = hdr_classes_fast(codes, pixels, portable, mask ? mask + x0 : NULL, count); x < pixels; x++) {
      uint32_t v; /* three codes and one byte past: the buffer has it */
      memcpy(&v, codes + 3 * x, 4);
      int triple = (int)((v | v >> 6 | v >> 12) & 63);
      fields += ct->count_of[triple];
      if (mask) mask[x0 + x] = ct->class_of[triple];
    }
    for (int c = 1; c <= 4; c++) count[c] += (long)(fields >> 16 * (c - 1) & 0xffff);
  }
}

int ar_hdr_fuse(const ar_image *const *images, const double *seconds, int n, const ar_response *r,
                const ar_hdr_options *options, ar_image *radiance, uint8_t *mask, ar_hdr_stats *stats) {
  ar_hdr_stats st = {0};
  if (stats) *stats = st;
  int rc = check_inputs(images, seconds, n, radiance);
  if (rc || !r) return rc ? rc : AR_EINVAL;
  ar_hdr_options o = options ? *options : (ar_hdr_options){0};
  double tolerance = o.ghost_tolerance > 0 ? o.ghost_tolerance : 0.25;
  tables tb = {.n = n};
  for (int c = 0; c < 3; c++)
    for (int z = 0; z < 256; z++) tb.logx[c][z] = r->exposure[c][z] > 0 ? log(r->exposure[c][z]) : -745;
  for (int i = 0; i < n; i++) {
    tb.log_t[i] = log(seconds[i]), tb.inv_t[i] = 1 / seconds[i];
    if (seconds[i] < seconds[tb.shortest]) tb.shortest = i;
    if (seconds[i] > seconds[tb.longest]) tb.longest = i;
  }
  st.reference = pick_reference(images, n);
  hdr_linear kernel; /* 200 KB: on the stack, nothing allocated */
  class_tables classes;
  long count[5] = {0};
  class_tables_init(&classes);
  hdr_linear_init(&kernel, r, seconds, n, st.reference, tolerance); /* the log path takes its slack */
  hdr_expected_values(&kernel, images);
  for (int y = 0; y < radiance->height; y++) {
    float *out = ar_image_at(radiance, 0, y);
    const uint8_t *rows[MAX_IMAGES];
    for (int i = 0; i < n; i++) rows[i] = ar_image_at(images[i], 0, y);
    uint8_t *mrow = mask ? mask + (size_t)y * radiance->width : NULL;
    if (!o.log_domain) {
      fuse_row_linear(&kernel, &classes, rows, radiance->width, o.portable, out, mrow, count);
      continue;
    }
    for (int x = 0; x < radiance->width; x++) {
      int code = 0;
      for (int c = 0; c < 3; c++) {
        uint8_t z[MAX_IMAGES];
        for (int i = 0; i < n; i++) z[i] = rows[i][3 * x + c];
        code |= fuse_value_log(&tb, &kernel, r, c, z, st.reference, &out[3 * x + c]) << 2 * c;
      }
      count[classes.class_of[code]]++;
      if (mrow) mrow[x] = classes.class_of[code];
    }
  }
  st.valid = count[AR_HDR_VALID] + count[AR_HDR_GHOST], st.ghost = count[AR_HDR_GHOST];
  st.saturated = count[AR_HDR_SATURATED], st.black = count[AR_HDR_BLACK];
  if (stats) *stats = st;
  return AR_OK;
}

#define RATIO_BINS 4096
#define RATIO_BIN_WIDTH 0.001 /* of ln(ratio): ratios from e^-2.048 to e^2.048 */

/* The median of a histogram of ln ratios (the ends hold everything beyond). */
static double histogram_median(const uint32_t *bins, long total) {
  long seen = 0;
  for (int b = 0; b < RATIO_BINS; b++)
    if ((seen += bins[b]) * 2 >= total) return exp((b + 0.5 - RATIO_BINS / 2) * RATIO_BIN_WIDTH);
  return 0;
}

int ar_hdr_consistency(const ar_image *const *images, const double *seconds, int n, const ar_response *response,
                       const ar_image *radiance, const uint8_t *mask, double *ratio) {
  int rc = check_inputs(images, seconds, n, radiance);
  if (rc || !response) return rc ? rc : AR_EINVAL;
  uint32_t bins[RATIO_BINS];
  for (int i = 0; i < n; i++) {
    memset(bins, 0, sizeof bins);
    long total = 0;
    for (int y = 0; y < radiance->height; y++) {
      const uint8_t *z = ar_image_at(images[i], 0, y);
      const float *e = ar_image_at(radiance, 0, y);
      for (int x = 0; x < radiance->width; x++) {
        if (mask && mask[(size_t)y * radiance->width + x] != AR_HDR_VALID) continue;
        for (int c = 0; c < 3; c++) {
          int v = z[3 * x + c];
          if (v <= 20 || v >= 235 || !(e[3 * x + c] > 0)) continue;
          double lr = log(response->exposure[c][v] / seconds[i] / e[3 * x + c]);
          int b = (int)floor(lr / RATIO_BIN_WIDTH) + RATIO_BINS / 2;
          bins[b < 0 ? 0 : b >= RATIO_BINS ? RATIO_BINS - 1 : b]++, total++;
        }
      }
    }
    ratio[i] = total >= 100 ? histogram_median(bins, total) : 0;
  }
  return AR_OK;
}

static double mean_value(const ar_image *img) {
  double sum = 0;
  long count = 0;
  int step = img->height > 256 ? img->height / 256 : 1;
  for (int y = 0; y < img->height; y += step) {
    const uint8_t *row = ar_image_at(img, 0, y);
    for (int x = 0; x < img->width * 3; x++) sum += row[x];
    count += img->width * 3;
  }
  return count ? sum / (double)count : 0;
}

int ar_hdr_check_order(const ar_image *const *images, const double *seconds, int n, int *shorter, int *longer) {
  if (n < 1 || n > MAX_IMAGES) return AR_EINVAL;
  double mean[MAX_IMAGES];
  for (int i = 0; i < n; i++) mean[i] = mean_value(images[i]);
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++)
      /* a longer exposure is brighter, by more than half a level where it is 25 % longer and the
       * shorter one is neither black nor clipped throughout */
      if (seconds[i] < seconds[j] && (mean[j] < mean[i] - 0.5 ||
                                      (seconds[j] >= 1.25 * seconds[i] && mean[i] > 2 && mean[i] < 253 && mean[j] < mean[i] + 0.5))) {
        *shorter = i, *longer = j;
        return AR_EINVAL;
      }
  return AR_OK;
}
