/* Fusing every probe bracket as it completes: the radiance and mask buffers are sized once, at
 * creation, so that a frame's trip through fusion allocates nothing. */
#include "arcapture.h"

#include <stdlib.h>
#include <string.h>

struct ar_hdr_fuser {
  ar_response response;
  ar_hdr_options options;
  ar_image radiance;
  uint8_t *mask;
};

int ar_hdr_fuser_create(ar_hdr_fuser **out, int width, int height, const ar_response *response,
                        const ar_hdr_options *options) {
  *out = NULL;
  if (width < 1 || height < 1 || !response) return AR_EINVAL;
  ar_hdr_fuser *f = calloc(1, sizeof *f);
  if (!f) return AR_ENOMEM;
  f->response = *response;
  if (options) f->options = *options;
  int rc = ar_image_alloc(&f->radiance, AR_PIX_RGBF, width, height);
  if (!rc && !(f->mask = malloc((size_t)width * height))) rc = AR_ENOMEM;
  if (rc) {
    ar_hdr_fuser_destroy(f);
    return rc;
  }
  *out = f;
  return AR_OK;
}

void ar_hdr_fuser_destroy(ar_hdr_fuser *f) {
  if (!f) return;
  ar_image_free(&f->radiance);
  free(f->mask);
  free(f);
}

int ar_hdr_fuser_fuse(ar_hdr_fuser *f, const ar_image *const *images, const double *seconds, int n,
                      int64_t bracket_id, int64_t t_ns, ar_hdr_frame *out) {
  memset(out, 0, sizeof *out);
  if (n < 1 || n > AR_HDR_MAX_EXPOSURES) return AR_EINVAL;
  int64_t start = ar_now_ns();
  int rc = ar_hdr_fuse(images, seconds, n, &f->response, &f->options, &f->radiance, f->mask, &out->stats);
  if (rc) return rc;
  out->ms = (double)(ar_now_ns() - start) * 1e-6;
  out->bracket_id = bracket_id, out->t_ns = t_ns, out->count = n;
  memcpy(out->seconds, seconds, sizeof *seconds * (size_t)n);
  out->radiance = &f->radiance, out->mask = f->mask;
  return AR_OK;
}
