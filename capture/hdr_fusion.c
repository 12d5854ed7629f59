/* HDR fusion: Debevec & Malik (1997) merge of bracketed 8-bit images through the inverse response,
 * with hat weights exactly zero at 0 and 255, motion rejected against a reference exposure, and the
 * pixels no exposure saw well (saturated, black) given bounds and flagged. */
#include "arcapture.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_IMAGES 32

int ar_response_load(const char *path, ar_response *out) {
  memset(out, 0, sizeof *out);
  FILE *f = fopen(path, "r");
  if (!f) {
    ar_log(AR_LOG_ERROR, "%s: cannot be opened", path);
    return AR_ENOENT;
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

/* The reference: the image with the most well-exposed pixels (sampled every 7th pixel). */
static int pick_reference(const ar_image *const *images, int n) {
  int best = 0;
  long best_count = -1;
  for (int i = 0; i < n; i++) {
    long count = 0;
    for (int y = 0; y < images[i]->height; y += 7) {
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
  double log_t[MAX_IMAGES], inv_t[MAX_IMAGES], t[MAX_IMAGES];
} tables;

/* One channel of one pixel. Returns the pixel's class. */
static int fuse_value(const tables *tb, const ar_response *r, int c, const uint8_t *z, int ref, bool linear,
                      double tolerance, float *out) {
  double ref_x = -1;
  if (z[ref] > 0 && z[ref] < 255) ref_x = r->exposure[c][z[ref]] * tb->inv_t[ref];
  double sw = 0, sum = 0;
  bool ghost = false;
  for (int i = 0; i < tb->n; i++) {
    double w = hat(z[i]);
    if (w == 0) continue;
    double x = r->exposure[c][z[i]] * tb->inv_t[i];
    if (ref_x > 0 && i != ref && fabs(x - ref_x) > tolerance * ref_x + r->exposure[c][1] * tb->inv_t[i]) {
      ghost = true; /* this exposure saw something else: motion */
      continue;
    }
    if (linear) w *= tb->t[i]; /* X / t has variance ~ E / t: weight by t as well (inverse variance) */
    sw += w;
    sum += w * (linear ? x : tb->logx[c][z[i]] - tb->log_t[i]);
  }
  if (sw > 0) {
    *out = (float)(linear ? sum / sw : exp(sum / sw));
    return ghost ? AR_HDR_GHOST : AR_HDR_VALID;
  }
  if (z[tb->shortest] == 255) { /* too bright for every exposure: at least this */
    *out = (float)(r->exposure[c][254] * tb->inv_t[tb->shortest]);
    return AR_HDR_SATURATED;
  }
  *out = (float)(r->exposure[c][1] * tb->inv_t[tb->longest] * 0.5); /* below one step of the longest */
  return AR_HDR_BLACK;
}

/* Per image and channel: X / t and the weight for every value, side by side (one cache line holds
 * both), as floats (the linear domain). */
typedef struct value_weight {
  float value, weight;
} value_weight;

typedef struct luts {
  value_weight vw[MAX_IMAGES][3][256];
  float step[MAX_IMAGES][3]; /* one step above black, X(1) / t: the ghost test's noise floor */
} luts;

/* The linear-domain merge of one row, branch-light: each channel sample independent. */
static void fuse_row_linear(const luts *lu, const tables *tb, const ar_response *r, const uint8_t *const *rows,
                            int width, int ref, float tolerance, float *out, uint8_t *mask, ar_hdr_stats *st) {
  int n = tb->n;
  for (int x = 0; x < width; x++) {
    int cls = AR_HDR_VALID;
    for (int c = 0; c < 3; c++) {
      int j = 3 * x + c, zr = rows[ref][j];
      float ref_v = zr > 0 && zr < 255 ? lu->vw[ref][c][zr].value : -1.0f;
      float sw = 0, sum = 0;
      bool ghost = false;
      float limit = tolerance * ref_v;
      for (int i = 0; i < n; i++) {
        value_weight p = lu->vw[i][c][rows[i][j]];
        bool off = ref_v > 0 && fabsf(p.value - ref_v) > limit + lu->step[i][c] && p.weight > 0;
        ghost |= off;
        float w = off ? 0 : p.weight;
        sw += w, sum += w * p.value;
      }
      if (sw > 0) {
        out[j] = sum / sw;
        if (ghost && cls == AR_HDR_VALID) cls = AR_HDR_GHOST;
        continue;
      }
      int k = rows[tb->shortest][j] == 255 ? AR_HDR_SATURATED : AR_HDR_BLACK;
      out[j] = (float)(k == AR_HDR_SATURATED ? r->exposure[c][254] * tb->inv_t[tb->shortest]
                                             : r->exposure[c][1] * tb->inv_t[tb->longest] * 0.5);
      if (cls == AR_HDR_VALID || cls == AR_HDR_GHOST) cls = k;
    }
    st->valid += cls == AR_HDR_VALID || cls == AR_HDR_GHOST;
    st->saturated += cls == AR_HDR_SATURATED, st->black += cls == AR_HDR_BLACK, st->ghost += cls == AR_HDR_GHOST;
    if (mask) mask[x] = (uint8_t)cls;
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
    tb.log_t[i] = log(seconds[i]), tb.inv_t[i] = 1 / seconds[i], tb.t[i] = seconds[i];
    if (seconds[i] < seconds[tb.shortest]) tb.shortest = i;
    if (seconds[i] > seconds[tb.longest]) tb.longest = i;
  }
  st.reference = pick_reference(images, n);
  luts lu; /* 100 KB: on the stack, nothing allocated */
  if (!o.log_domain)
    for (int i = 0; i < n; i++) {
      for (int z = 0; z < 256; z++)
        for (int c = 0; c < 3; c++)
          lu.vw[i][c][z] = (value_weight){(float)(r->exposure[c][z] / seconds[i]), (float)(hat(z) * seconds[i])};
      for (int c = 0; c < 3; c++) lu.step[i][c] = (float)(r->exposure[c][1] / seconds[i]);
    }
  for (int y = 0; y < radiance->height; y++) {
    float *out = ar_image_at(radiance, 0, y);
    const uint8_t *rows[MAX_IMAGES];
    for (int i = 0; i < n; i++) rows[i] = ar_image_at(images[i], 0, y);
    uint8_t *mrow = mask ? mask + (size_t)y * radiance->width : NULL;
    if (!o.log_domain) {
      fuse_row_linear(&lu, &tb, r, rows, radiance->width, st.reference, (float)tolerance, out, mrow, &st);
      continue;
    }
    for (int x = 0; x < radiance->width; x++) {
      int cls = AR_HDR_VALID;
      for (int c = 0; c < 3; c++) {
        uint8_t z[MAX_IMAGES];
        for (int i = 0; i < n; i++) z[i] = rows[i][3 * x + c];
        int k = fuse_value(&tb, r, c, z, st.reference, false, tolerance, &out[3 * x + c]);
        if (k != AR_HDR_VALID && (cls == AR_HDR_VALID || k == AR_HDR_GHOST)) cls = k;
      }
      st.valid += cls == AR_HDR_VALID || cls == AR_HDR_GHOST;
      st.saturated += cls == AR_HDR_SATURATED, st.black += cls == AR_HDR_BLACK, st.ghost += cls == AR_HDR_GHOST;
      if (mrow) mrow[x] = (uint8_t)cls;
    }
  }
  if (stats) *stats = st;
  return AR_OK;
}
