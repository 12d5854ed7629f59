/* Tag patterns from libapriltag's own code books and renderer (apriltag_to_image). */
#include "artracking.h"

#include "families.h"

#include <common/image_u8.h>
#include <string.h>

/* Copies the library's rendering; a 2-bit border (Kalibr) adds one black ring inside the rim. */
static int copy_pattern(const image_u8_t *im, const apriltag_family_t *fam, int border_bits,
                        ar_tag_pattern *out) {
  int extra = border_bits - 1, n = im->width + 2 * extra;
  if (n > 16 || fam->reversed_border) return AR_EINVAL;
  out->total_width = n;
  out->width_at_border = fam->width_at_border + 2 * extra;
  memset(out->black, 0, sizeof out->black);
  int rim = (fam->total_width - fam->width_at_border) / 2; /* white cells outside the black */
  for (int y = 0; y < n; y++)
    for (int x = 0; x < n; x++) {
      bool in_black_square = x >= rim && y >= rim && x < n - rim && y < n - rim;
      int sx = x - extra, sy = y - extra;
      bool inner = sx >= rim + 1 && sy >= rim + 1 && sx < im->width - rim - 1 && sy < im->height - rim - 1;
      if (extra && !inner) out->black[y][x] = in_black_square;
      else out->black[y][x] = im->buf[sy * im->stride + sx] < 128;
    }
  return AR_OK;
}

int ar_tag_pattern_get(const char *family, int border_bits, int id, ar_tag_pattern *out) {
  memset(out, 0, sizeof *out);
  const ar_family_entry *fe = ar_family_find(family);
  if (!fe) return AR_EINVAL;
  apriltag_family_t *fam = fe->create();
  if (!fam) return AR_ENOMEM;
  int rc = AR_ERANGE;
  if (id >= 0 && (uint32_t)id < fam->ncodes) {
    image_u8_t *im = apriltag_to_image(fam, id);
    rc = im ? copy_pattern(im, fam, border_bits, out) : AR_ENOMEM;
    image_u8_destroy(im);
  }
  fe->destroy(fam);
  return rc;
}
