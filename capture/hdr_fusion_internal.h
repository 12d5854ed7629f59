/* Inside HDR fusion: the linear-domain kernel's tables and its per-sample result codes. */
#ifndef AR_HDR_FUSION_INTERNAL_H
#define AR_HDR_FUSION_INTERNAL_H

#include "arcapture.h"

#define HDR_MAX_IMAGES AR_HDR_MAX_EXPOSURES
#define HDR_CHUNK_PIXELS 512 /* the most pixels hdr_fuse_samples takes at once (a multiple of 8) */

enum { HDR_SAMPLE_VALID, HDR_SAMPLE_GHOST, HDR_SAMPLE_SATURATED, HDR_SAMPLE_BLACK };

#define HDR_SLACK_LEVELS 4 /* values a sample may be off by (rounding, JPEG, noise) before motion is called */

typedef struct hdr_linear {
  int n, reference, shortest, longest;
  float tolerance;
  float x[3 * 256]; /* the response X(z), channel by channel */
  float slack[8];   /* by octave of z (1, 2-3, 4-7, ..., 128-255): the most X may be off, relative,
                       by HDR_SLACK_LEVELS values, over the octave and the channels */
  float inv_t[HDR_MAX_IMAGES], t[HDR_MAX_IMAGES];
  float saturated_bound[3], black_bound[3];
  /* expect[i][c * 256 + z]: the X / t image i should show where the reference shows z in channel c
   * (the motion test's prediction: the response's X(z) / t_ref, corrected by the intensity map
   * measured between the two images; hdr_expected_values) */
  float expect[HDR_MAX_IMAGES][3 * 256];
  float allow[HDR_MAX_IMAGES][3 * 256]; /* how far from expect a static sample may be, in X / t
                                           (infinite where the reference is near clipping) */
} hdr_linear;

void hdr_linear_init(hdr_linear *k, const ar_response *r, const double *seconds, int n, int reference,
                     double tolerance);
/* Fills k->expect from the images (after hdr_linear_init): hdr_intensity_map.c. */
void hdr_expected_values(hdr_linear *k, const ar_image *const *images);
/* The motion test's relative slack at value z (its octave's). */
float hdr_slack(const hdr_linear *k, int z);
/* Fuses pixels (<= HDR_CHUNK_PIXELS) x 3 samples from rows[i] (each image's row, starting at the same pixel) into out,
 * with one code per sample. portable: the plain C kernel even where AVX2 is there. */
void hdr_fuse_samples(const hdr_linear *k, const uint8_t *const *rows, int pixels, bool portable, float *out,
                      uint8_t *codes);

/* The pixel classes (ar_hdr_pixel) of the first pixels of a stretch from their 3 sample codes each,
 * into mask (may be NULL) and count[class]; returns how many it did (0 unless AVX2 and not portable:
 * the caller does the rest). */
int hdr_classes_fast(const uint8_t *codes, int pixels, bool portable, uint8_t *mask, long count[5]);

#endif
