/* The linear-domain merge of one stretch of a row: per channel sample the weighted mean of X(z) / t
 * with weights hat(z) x t, exposures that disagree with the reference left out (motion). Two kernels
 * that give the same floats: a portable one, and an AVX2 one (8 samples at a time, one gather of
 * the response per image; the channel of each lane from one of three patterns, since 8 samples
 * are 2 2/3 pixels) chosen at run time where the processor has it. */
#include "hdr_fusion_internal.h"

#include <math.h>
#include <stdalign.h>
#include <string.h>

void hdr_linear_init(hdr_linear *k, const ar_response *r, const double *seconds, int n, int reference,
                     double tolerance) {
  memset(k, 0, sizeof *k);
  k->n = n, k->reference = reference, k->tolerance = (float)tolerance;
  for (int c = 0; c < 3; c++)
    for (int z = 0; z < 256; z++) k->x[c * 256 + z] = (float)r->exposure[c][z];
  for (int i = 0; i < n; i++) {
    k->inv_t[i] = (float)(1 / seconds[i]), k->t[i] = (float)seconds[i];
    if (seconds[i] < seconds[k->shortest]) k->shortest = i;
    if (seconds[i] > seconds[k->longest]) k->longest = i;
  }
  for (int c = 0; c < 3; c++) {
    k->saturated_bound[c] = k->x[c * 256 + 254] * k->inv_t[k->shortest];
    k->black_bound[c] = k->x[c * 256 + 1] * k->inv_t[k->longest] * 0.5f;
  }
}

static int hat(int z) { return z < 255 - z ? z : 255 - z; }

/* Samples from..count-1 of a stretch that starts at a pixel (so sample j is channel j % 3). */
static void fuse_samples_portable(const hdr_linear *k, const uint8_t *const *rows, int from, int count, float *out,
                                  uint8_t *codes) {
  const uint8_t *ref_row = rows[k->reference];
  for (int j = from; j < count; j++) {
    int c = j % 3, zr = ref_row[j];
    const float *x = k->x + c * 256;
    bool ref_ok = zr > 0 && zr < 255;
    float ref_v = x[zr] * k->inv_t[k->reference], limit = k->tolerance * ref_v;
    float sw = 0, sum = 0;
    bool ghost = false;
    for (int i = 0; i < k->n; i++) {
      int z = rows[i][j];
      float v = x[z] * k->inv_t[i], w = (float)hat(z) * k->t[i];
      bool off = ref_ok && w > 0 && fabsf(v - ref_v) > limit + x[1] * k->inv_t[i];
      ghost |= off;
      if (off) continue;
      sw += w, sum += w * v;
    }
    if (sw > 0) {
      out[j] = sum / sw, codes[j] = ghost ? HDR_SAMPLE_GHOST : HDR_SAMPLE_VALID;
    } else if (rows[k->shortest][j] == 255) {
      out[j] = k->saturated_bound[c], codes[j] = HDR_SAMPLE_SATURATED;
    } else {
      out[j] = k->black_bound[c], codes[j] = HDR_SAMPLE_BLACK;
    }
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>

/* Lane l of block b (8 samples from sample 8b) is channel (8b + l) % 3: three patterns. */
typedef struct lane_pattern {
  __m256i offset;                  /* channel x 256 */
  __m256 step, saturated, black; /* X(1), and the two bounds, per lane's channel */
} lane_pattern;

__attribute__((target("avx2"))) static void patterns(const hdr_linear *k, lane_pattern p[3]) {
  for (int b = 0; b < 3; b++) {
    alignas(32) int off[8];
    alignas(32) float step[8], sat[8], black[8];
    for (int l = 0; l < 8; l++) {
      int c = (8 * b + l) % 3;
      off[l] = c * 256, step[l] = k->x[c * 256 + 1], sat[l] = k->saturated_bound[c], black[l] = k->black_bound[c];
    }
    p[b].offset = _mm256_load_si256((const __m256i *)off);
    p[b].step = _mm256_load_ps(step), p[b].saturated = _mm256_load_ps(sat), p[b].black = _mm256_load_ps(black);
  }
}

__attribute__((target("avx2"))) static __m256i load8(const uint8_t *p) {
  return _mm256_cvtepu8_epi32(_mm_loadl_epi64((const __m128i *)p));
}

/* Eight samples' codes as eight bytes. */
__attribute__((target("avx2"))) static void store_codes(__m256i code, uint8_t *to) {
  __m256i bytes = _mm256_packus_epi16(_mm256_packs_epi32(code, code), _mm256_setzero_si256());
  uint32_t low = (uint32_t)_mm_cvtsi128_si32(_mm256_castsi256_si128(bytes));
  uint32_t high = (uint32_t)_mm_cvtsi128_si32(_mm256_extracti128_si256(bytes, 1));
  memcpy(to, &low, 4), memcpy(to + 4, &high, 4);
}

/* Blocks of 8 samples; n is a constant where it is inlined, so the images' loop unrolls. Returns
 * how many samples it did. */
__attribute__((target("avx2"), always_inline)) static inline int fuse_blocks(const hdr_linear *k, int n,
                                                                             const uint8_t *const *rows, int count,
                                                                             float *out, uint8_t *codes) {
  lane_pattern pat[3];
  patterns(k, pat);
  const __m256 abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff));
  const __m256i zero = _mm256_setzero_si256(), v255 = _mm256_set1_epi32(255);
  const __m256 tolerance = _mm256_set1_ps(k->tolerance), fzero = _mm256_setzero_ps();
  const __m256 never = _mm256_set1_ps(INFINITY);
  __m256 inv_t[HDR_MAX_IMAGES], t[HDR_MAX_IMAGES], step[HDR_MAX_IMAGES][3];
  for (int i = 0; i < n; i++) {
    inv_t[i] = _mm256_set1_ps(k->inv_t[i]), t[i] = _mm256_set1_ps(k->t[i]);
    for (int b = 0; b < 3; b++) step[i][b] = _mm256_mul_ps(pat[b].step, inv_t[i]);
  }
  const uint8_t *short_row = rows[k->shortest];
  int j = 0;
  for (int b = 0; j + 8 <= count; j += 8, b = b == 2 ? 0 : b + 1) {
    const lane_pattern *p = &pat[b];
    __m256i zr = load8(rows[k->reference] + j);
    __m256 ref_v = _mm256_mul_ps(_mm256_i32gather_ps(k->x, _mm256_add_epi32(zr, p->offset), 4), inv_t[k->reference]);
    __m256 ref_ok = _mm256_castsi256_ps(_mm256_and_si256(_mm256_cmpgt_epi32(zr, zero), _mm256_cmpgt_epi32(v255, zr)));
    /* a clipped reference rejects nothing: its limit is infinite */
    __m256 limit = _mm256_blendv_ps(never, _mm256_mul_ps(tolerance, ref_v), ref_ok);
    __m256 sw = fzero, sum = fzero, ghost = fzero;
    for (int i = 0; i < n; i++) {
      __m256i z = load8(rows[i] + j);
      __m256 v = i == k->reference ? ref_v
                                   : _mm256_mul_ps(_mm256_i32gather_ps(k->x, _mm256_add_epi32(z, p->offset), 4), inv_t[i]);
      __m256i h = _mm256_min_epi32(z, _mm256_sub_epi32(v255, z));
      __m256 w = _mm256_mul_ps(_mm256_cvtepi32_ps(h), t[i]);
      __m256 d = _mm256_and_ps(_mm256_sub_ps(v, ref_v), abs_mask);
      __m256 far = _mm256_cmp_ps(d, _mm256_add_ps(limit, step[i][b]), _CMP_GT_OQ);
      __m256 off = _mm256_and_ps(far, _mm256_castsi256_ps(_mm256_cmpgt_epi32(h, zero)));
      ghost = _mm256_or_ps(ghost, off);
      w = _mm256_andnot_ps(off, w);
      sw = _mm256_add_ps(sw, w), sum = _mm256_add_ps(sum, _mm256_mul_ps(w, v));
    }
    __m256 seen = _mm256_cmp_ps(sw, fzero, _CMP_GT_OQ);
    __m256i saturated = _mm256_cmpeq_epi32(load8(short_row + j), v255);
    __m256 bound = _mm256_blendv_ps(p->black, p->saturated, _mm256_castsi256_ps(saturated));
    _mm256_storeu_ps(out + j, _mm256_blendv_ps(bound, _mm256_div_ps(sum, sw), seen));
    /* seen: ghost ? 1 : 0; unseen: saturated ? 2 : 3 (the masks are -1 or 0) */
    __m256i seen_i = _mm256_castps_si256(seen);
    __m256i code = _mm256_or_si256(
        _mm256_and_si256(seen_i, _mm256_and_si256(_mm256_castps_si256(ghost), _mm256_set1_epi32(HDR_SAMPLE_GHOST))),
        _mm256_andnot_si256(seen_i, _mm256_add_epi32(_mm256_set1_epi32(HDR_SAMPLE_BLACK), saturated)));
    store_codes(code, codes + j);
  }
  return j;
}

/* Returns how many samples it did (whole blocks of 8). */
__attribute__((target("avx2"))) static int fuse_samples_avx2(const hdr_linear *k, const uint8_t *const *rows,
                                                              int pixels, float *out, uint8_t *codes) {
  int count = 3 * pixels;
  switch (k->n) { /* the usual counts unrolled */
  case 1: return fuse_blocks(k, 1, rows, count, out, codes);
  case 2: return fuse_blocks(k, 2, rows, count, out, codes);
  case 3: return fuse_blocks(k, 3, rows, count, out, codes);
  case 4: return fuse_blocks(k, 4, rows, count, out, codes);
  case 5: return fuse_blocks(k, 5, rows, count, out, codes);
  default: return fuse_blocks(k, k->n, rows, count, out, codes);
  }
}

static bool have_avx2(void) { return __builtin_cpu_supports("avx2"); }
#endif

void hdr_fuse_samples(const hdr_linear *k, const uint8_t *const *rows, int pixels, bool portable, float *out,
                      uint8_t *codes) {
  int count = 3 * pixels, done = 0;
#if defined(__x86_64__) && defined(__GNUC__)
  if (!portable && have_avx2()) done = fuse_samples_avx2(k, rows, pixels, out, codes);
#else
  (void)portable;
#endif
  fuse_samples_portable(k, rows, done, count, out, codes);
}
