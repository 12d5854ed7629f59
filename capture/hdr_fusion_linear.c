/* The linear-domain merge of one stretch of a row: per channel sample the weighted mean of X(z) / t
 * with weights hat(z) x t, exposures that disagree with what the reference predicts for them left out
 * (motion; the prediction from the intensity map between the two: hdr_intensity_map.c). Two kernels
 * that give the same floats: a portable one, and an AVX2 one (8 samples at a time, one gather of
 * the response per image; the channel of each lane from one of three patterns, since 8 samples are
 * 2 2/3 pixels) chosen at run time where the processor has it. Motion: a sample further from the
 * reference than the tolerance plus both samples' slack (what HDR_SLACK_LEVELS values of rounding,
 * JPEG and noise do to X at that octave of z) is left out. */
#include "hdr_fusion_internal.h"

#include <math.h>
#include <stdalign.h>
#include <string.h>

/* floor(log2(z)) for z >= 1 (0 for 0). */
static int octave_of(int z) { return z > 0 ? 31 - __builtin_clz((unsigned)z) : 0; }

void hdr_linear_init(hdr_linear *k, const ar_response *r, const double *seconds, int n, int reference,
                     double tolerance) {
  memset(k, 0, sizeof *k);
  k->n = n, k->reference = reference, k->tolerance = (float)tolerance;
  for (int c = 0; c < 3; c++)
    for (int z = 0; z < 256; z++) {
      const double *x = r->exposure[c];
      k->x[c * 256 + z] = (float)x[z];
      int lo = z < HDR_SLACK_LEVELS ? 0 : z - HDR_SLACK_LEVELS, hi = z > 255 - HDR_SLACK_LEVELS ? 255 : z + HDR_SLACK_LEVELS;
      if (z == 0 || z == 255 || !(x[z] > 0)) continue;
      float relative = (float)(fmax(x[hi] - x[z], x[z] - x[lo]) / x[z]);
      int octave = octave_of(z);
      if (relative > k->slack[octave]) k->slack[octave] = relative;
    }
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

float hdr_slack(const hdr_linear *k, int z) { return k->slack[octave_of(z)]; }

static int hat(int z) { return z < 255 - z ? z : 255 - z; }

/* Samples from..count-1 of a stretch that starts at a pixel (so sample j is channel j % 3). */
static void fuse_samples_portable(const hdr_linear *k, const uint8_t *const *rows, int from, int count, float *out,
                                  uint8_t *codes) {
  const uint8_t *ref_row = rows[k->reference];
  for (int j = from; j < count; j++) {
    int c = j % 3, zr = ref_row[j];
    const float *x = k->x + c * 256;
    float sw = 0, sum = 0;
    bool ghost = false;
    for (int i = 0; i < k->n; i++) {
      int z = rows[i][j];
      float v = x[z] * k->inv_t[i], w = (float)hat(z) * k->t[i], e = k->expect[i][c * 256 + zr];
      bool off = w > 0 && fabsf(v - e) > k->allow[i][c * 256 + zr] + k->slack[octave_of(z)] * v;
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
  __m256 saturated, black;         /* the two bounds, per lane's channel */
} lane_pattern;

__attribute__((target("avx2"))) static void patterns(const hdr_linear *k, lane_pattern p[3]) {
  for (int b = 0; b < 3; b++) {
    alignas(32) int off[8];
    alignas(32) float sat[8], black[8];
    for (int l = 0; l < 8; l++) {
      int c = (8 * b + l) % 3;
      off[l] = c * 256, sat[l] = k->saturated_bound[c], black[l] = k->black_bound[c];
    }
    p[b].offset = _mm256_load_si256((const __m256i *)off);
    p[b].saturated = _mm256_load_ps(sat), p[b].black = _mm256_load_ps(black);
  }
}

__attribute__((target("avx2"))) static __m256i load8(const uint8_t *p) {
  return _mm256_cvtepu8_epi32(_mm_loadl_epi64((const __m128i *)p));
}

/* The relative slack of 8 values by their octave: floor(log2(z)) from the float's exponent, then a
 * lookup in the 8-entry table held in a register. */
__attribute__((target("avx2"))) static __m256 slack_of(__m256 table, __m256i z) {
  __m256i octave = _mm256_sub_epi32(_mm256_srli_epi32(_mm256_castps_si256(_mm256_cvtepi32_ps(z)), 23), _mm256_set1_epi32(127));
  return _mm256_permutevar8x32_ps(table, octave); /* z = 0 gives a stray octave: its weight is 0 anyway */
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
  const __m256 fzero = _mm256_setzero_ps();
  const __m256 slack = _mm256_loadu_ps(k->slack);
  __m256 inv_t[HDR_MAX_IMAGES], t[HDR_MAX_IMAGES];
  for (int i = 0; i < n; i++) inv_t[i] = _mm256_set1_ps(k->inv_t[i]), t[i] = _mm256_set1_ps(k->t[i]);
  const uint8_t *short_row = rows[k->shortest];
  int j = 0;
  for (int b = 0; j + 8 <= count; j += 8, b = b == 2 ? 0 : b + 1) {
    const lane_pattern *p = &pat[b];
    __m256i zr = load8(rows[k->reference] + j);
    __m256i ref_index = _mm256_add_epi32(zr, p->offset);
    __m256 sw = fzero, sum = fzero, ghost = fzero;
    for (int i = 0; i < n; i++) {
      __m256i z = load8(rows[i] + j);
      __m256 v = _mm256_mul_ps(_mm256_i32gather_ps(k->x, _mm256_add_epi32(z, p->offset), 4), inv_t[i]);
      __m256 e = _mm256_i32gather_ps(k->expect[i], ref_index, 4);
      __m256 limit = _mm256_i32gather_ps(k->allow[i], ref_index, 4); /* infinite where the reference is near clipping */
      __m256i h = _mm256_min_epi32(z, _mm256_sub_epi32(v255, z));
      __m256 w = _mm256_mul_ps(_mm256_cvtepi32_ps(h), t[i]);
      __m256 d = _mm256_and_ps(_mm256_sub_ps(v, e), abs_mask);
      __m256 far = _mm256_cmp_ps(d, _mm256_add_ps(limit, _mm256_mul_ps(slack_of(slack, z), v)), _CMP_GT_OQ);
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

/* The pixel classes of 16 pixels at a time from their 48 sample codes: the three channels' codes
 * unzipped by byte shuffles, the first channel no exposure saw decides (codes 2 and 3 are already
 * AR_HDR_SATURATED and AR_HDR_BLACK), then motion (AR_HDR_GHOST), else AR_HDR_VALID; counted by
 * sums of absolute differences. Returns the pixels done. */
__attribute__((target("avx2"))) static int classes_avx2(const uint8_t *codes, int pixels, uint8_t *mask,
                                                         long count[5]) {
  static const int8_t unzip[3][3][16] = {
      {{0, 3, 6, 9, 12, 15, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1},
       {-1, -1, -1, -1, -1, -1, 2, 5, 8, 11, 14, -1, -1, -1, -1, -1},
       {-1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, 1, 4, 7, 10, 13}},
      {{1, 4, 7, 10, 13, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1},
       {-1, -1, -1, -1, -1, 0, 3, 6, 9, 12, 15, -1, -1, -1, -1, -1},
       {-1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, 2, 5, 8, 11, 14}},
      {{2, 5, 8, 11, 14, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1},
       {-1, -1, -1, -1, -1, 1, 4, 7, 10, 13, -1, -1, -1, -1, -1, -1},
       {-1, -1, -1, -1, -1, -1, -1, -1, -1, -1, 0, 3, 6, 9, 12, 15}}};
  __m128i sh[3][3];
  for (int c = 0; c < 3; c++)
    for (int part = 0; part < 3; part++) sh[c][part] = _mm_loadu_si128((const __m128i *)unzip[c][part]);
  const __m128i one = _mm_set1_epi8(1), zero = _mm_setzero_si128();
  __m128i sums[5] = {zero, zero, zero, zero, zero};
  int x = 0;
  for (; x + 16 <= pixels; x += 16) {
    const uint8_t *p = codes + 3 * x;
    __m128i in[3] = {_mm_loadu_si128((const __m128i *)p), _mm_loadu_si128((const __m128i *)(p + 16)),
                     _mm_loadu_si128((const __m128i *)(p + 32))};
    __m128i ch[3];
    for (int c = 0; c < 3; c++)
      ch[c] = _mm_or_si128(_mm_or_si128(_mm_shuffle_epi8(in[0], sh[c][0]), _mm_shuffle_epi8(in[1], sh[c][1])),
                           _mm_shuffle_epi8(in[2], sh[c][2]));
    __m128i first = zero;
    for (int c = 2; c >= 0; c--) first = _mm_blendv_epi8(first, ch[c], _mm_cmpgt_epi8(ch[c], one));
    __m128i ghost = _mm_or_si128(_mm_or_si128(_mm_cmpeq_epi8(ch[0], one), _mm_cmpeq_epi8(ch[1], one)),
                                 _mm_cmpeq_epi8(ch[2], one));
    __m128i seen = _mm_blendv_epi8(_mm_set1_epi8(AR_HDR_VALID), _mm_set1_epi8(AR_HDR_GHOST), ghost);
    __m128i cls = _mm_blendv_epi8(seen, first, _mm_cmpgt_epi8(first, zero));
    if (mask) _mm_storeu_si128((__m128i *)(mask + x), cls);
    for (int k = 1; k <= 4; k++)
      sums[k] = _mm_add_epi64(sums[k], _mm_sad_epu8(_mm_and_si128(_mm_cmpeq_epi8(cls, _mm_set1_epi8((char)k)), one), zero));
  }
  for (int k = 1; k <= 4; k++) count[k] += _mm_cvtsi128_si64(sums[k]) + _mm_extract_epi64(sums[k], 1);
  return x;
}

static bool have_avx2(void) { return __builtin_cpu_supports("avx2"); }
#endif

int hdr_classes_fast(const uint8_t *codes, int pixels, bool portable, uint8_t *mask, long count[5]) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (!portable && have_avx2()) return classes_avx2(codes, pixels, mask, count);
#else
  (void)codes, (void)pixels, (void)portable, (void)mask, (void)count;
#endif
  return 0;
}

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
