/* AprilTag detection through libapriltag, with Kalibr's 2-cell-border grids as a family of the
 * same codes and a wider border, and the pixel-centre convention converted once, here. */
#include "artracking.h"

#include "families.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct ar_detector {
  apriltag_detector_t *td;
  bool second_pass;     /* Kalibr grids: also look in the image with black shrunk by 1 px */
  uint8_t *shrunk;      /* that image, kept between frames (grown when a frame is larger) */
  size_t shrunk_size;
  apriltag_family_t *family;       /* the library's */
  apriltag_family_t wide;          /* a copy with a 2-cell border, when asked */
  uint32_t *wide_bit_x, *wide_bit_y;
  void (*destroy)(apriltag_family_t *);
};

/* The same codes inside a border two cells wide: the black square grows by 2 cells and every bit
 * moves one cell inwards (what Kalibr's AprilGrid prints). */
static int widen(ar_detector *d) {
  apriltag_family_t *f = d->family;
  d->wide = *f;
  d->wide_bit_x = malloc(sizeof(uint32_t) * f->nbits);
  d->wide_bit_y = malloc(sizeof(uint32_t) * f->nbits);
  if (!d->wide_bit_x || !d->wide_bit_y) return AR_ENOMEM;
  for (uint32_t i = 0; i < f->nbits; i++) d->wide_bit_x[i] = f->bit_x[i] + 1, d->wide_bit_y[i] = f->bit_y[i] + 1;
  d->wide.bit_x = d->wide_bit_x;
  d->wide.bit_y = d->wide_bit_y;
  d->wide.width_at_border = f->width_at_border + 2;
  d->wide.total_width = f->total_width + 2;
  static char name[] = "tag36h11-border2";
  d->wide.name = name;
  return AR_OK;
}

int ar_detector_create(ar_detector **out, const ar_detector_desc *desc) {
  *out = NULL;
  ar_detector_desc o = desc ? *desc : (ar_detector_desc){0};
  const char *name = o.family ? o.family : "tag36h11";
  int border = o.border_bits ? o.border_bits : 1;
  if (border != 1 && border != 2) return AR_EINVAL;
  const ar_family_entry *fe = ar_family_find(name);
  if (!fe) return AR_EINVAL;
  ar_detector *d = calloc(1, sizeof *d);
  if (!d) return AR_ENOMEM;
  d->family = fe->create();
  d->destroy = fe->destroy;
  d->td = apriltag_detector_create();
  int rc = d->family && d->td ? AR_OK : AR_ENOMEM;
  if (!rc && border == 2) rc = widen(d);
  if (rc) {
    ar_detector_destroy(d);
    return rc;
  }
  apriltag_detector_add_family_bits(d->td, border == 2 ? &d->wide : d->family, o.max_hamming > 0 ? o.max_hamming : 2);
  d->td->quad_decimate = (float)(o.decimate > 0 ? o.decimate : 2);
  d->td->quad_sigma = (float)o.blur;
  d->td->refine_edges = !o.no_refine_edges;
  d->td->nthreads = o.threads > 0 ? o.threads : 1;
  /* Kalibr grids join neighbouring tags by small corner squares; deglitching the thresholded image
   * (a morphological open and close) separates most of them (EuRoC's grid: 35 of 36, not 32). */
  d->td->qtp.deglitch = border == 2 || o.deglitch;
  d->second_pass = border == 2;
  *out = d;
  return AR_OK;
}

void ar_detector_destroy(ar_detector *d) {
  if (!d) return;
  if (d->td) apriltag_detector_destroy(d->td);
  if (d->family) d->destroy(d->family);
  free(d->wide_bit_x);
  free(d->wide_bit_y);
  free(d->shrunk);
  free(d);
}

static void copy_detection(const apriltag_detection_t *t, ar_detection *out) {
  out->id = t->id;
  out->hamming = t->hamming;
  out->margin = t->decision_margin;
  for (int k = 0; k < 4; k++) { /* AprilTag's pixel centres are at +0.5: OpenCV's at 0 */
    out->corners[k][0] = t->p[k][0] - 0.5;
    out->corners[k][1] = t->p[k][1] - 0.5;
  }
}

/* A 3 x 3 maximum: black regions shrink by one pixel, which parts the corner squares of a Kalibr grid
 * from the tags they touch. */
static void shrink_black(const ar_image *gray, uint8_t *out) {
  int w = gray->width, h = gray->height;
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      uint8_t m = 0;
      for (int dy = y > 0 ? -1 : 0; dy <= (y + 1 < h ? 1 : 0); dy++) {
        const uint8_t *row = ar_image_at(gray, 0, y + dy);
        for (int dx = x > 0 ? -1 : 0; dx <= (x + 1 < w ? 1 : 0); dx++) m = row[x + dx] > m ? row[x + dx] : m;
      }
      out[(size_t)y * w + x] = m;
    }
}

/* A tag found in the shrunk image is 1 px too small on every side: its edges move back out by the
 * square's support r (|nx| + |ny|), and the corners are the new edges' crossings. */
static void regrow(ar_detection *t) {
  double lines[4][3]; /* a x + b y = c, normal (a, b) pointing out of the tag */
  double cx = 0, cy = 0;
  for (int k = 0; k < 4; k++) cx += t->corners[k][0] / 4, cy += t->corners[k][1] / 4;
  for (int k = 0; k < 4; k++) {
    const double *p = t->corners[k], *q = t->corners[(k + 1) % 4];
    double a = q[1] - p[1], b = p[0] - q[0], n = sqrt(a * a + b * b);
    a /= n, b /= n;
    if (a * (p[0] - cx) + b * (p[1] - cy) < 0) a = -a, b = -b;
    lines[k][0] = a, lines[k][1] = b, lines[k][2] = a * p[0] + b * p[1] + (fabs(a) + fabs(b));
  }
  for (int k = 0; k < 4; k++) { /* corner k lies on edges k - 1 and k */
    const double *l1 = lines[(k + 3) % 4], *l2 = lines[k];
    double det = l1[0] * l2[1] - l1[1] * l2[0];
    if (fabs(det) < 1e-9) continue;
    t->corners[k][0] = (l1[2] * l2[1] - l1[1] * l2[2]) / det;
    t->corners[k][1] = (l1[0] * l2[2] - l1[2] * l2[0]) / det;
  }
}

/* The same tag found by the first pass: same id, centre within a quarter of the tag's size. */
static bool already_found(const ar_detection *out, int n, const apriltag_detection_t *t) {
  double size = hypot(t->p[0][0] - t->p[2][0], t->p[0][1] - t->p[2][1]);
  for (int k = 0; k < n; k++) {
    if (out[k].id != t->id) continue;
    double cx = 0, cy = 0;
    for (int q = 0; q < 4; q++) cx += out[k].corners[q][0] / 4 + 0.125, cy += out[k].corners[q][1] / 4 + 0.125;
    if (hypot(cx - t->c[0], cy - t->c[1]) < size / 4) return true;
  }
  return false;
}

/* Appends the library's detections to out (from n); with dedup, those the first pass has. */
static int run_library(ar_detector *d, image_u8_t *im, ar_detection *out, int max, int n, bool dedup) {
  zarray_t *found = apriltag_detector_detect(d->td, im);
  if (!found) return -1;
  int total = zarray_size(found), first = n < max ? n : max;
  for (int i = 0; i < total; i++) {
    apriltag_detection_t *t;
    zarray_get(found, i, &t);
    if (dedup && already_found(out, first, t)) continue; /* the first pass's corners are the better ones */
    if (n < max) copy_detection(t, &out[n]);
    n++;
  }
  apriltag_detections_destroy(found);
  return n;
}

int ar_detect(ar_detector *d, const ar_image *gray, ar_detection *out, int max, int *count) {
  *count = 0;
  if (!d || !gray || gray->format != AR_PIX_GRAY8 || !gray->data) return AR_EINVAL;
  if (gray->width < 5 || gray->height < 5) {
    ar_log(AR_LOG_WARN, "image %dx%d is smaller than 5 pixels a side: no tags looked for", gray->width, gray->height);
    return AR_EINVAL;
  }
  image_u8_t im = {.width = gray->width, .height = gray->height, .stride = (int32_t)gray->stride,
                   .buf = gray->data};
  int n = run_library(d, &im, out, max, 0, false);
  if (n < 0) return AR_ENOMEM;
  if (d->second_pass) {
    size_t size = (size_t)gray->width * gray->height;
    if (size > d->shrunk_size) {
      uint8_t *b = realloc(d->shrunk, size);
      if (!b) return AR_ENOMEM;
      d->shrunk = b, d->shrunk_size = size;
    }
    shrink_black(gray, d->shrunk);
    image_u8_t sm = {.width = gray->width, .height = gray->height, .stride = gray->width, .buf = d->shrunk};
    int first = n;
    n = run_library(d, &sm, out, max, n, true);
    if (n < 0) return AR_ENOMEM;
    for (int i = first; i < n && i < max; i++) regrow(&out[i]);
  }
  *count = n;
  return AR_OK;
}

int ar_detect_region(ar_detector *d, const ar_image *gray, const int rect[4], ar_detection *out, int max,
                     int *count) {
  *count = 0;
  if (!gray) return AR_EINVAL;
  int x0 = rect[0] < 0 ? 0 : rect[0], y0 = rect[1] < 0 ? 0 : rect[1];
  int x1 = rect[0] + rect[2] > gray->width ? gray->width : rect[0] + rect[2];
  int y1 = rect[1] + rect[3] > gray->height ? gray->height : rect[1] + rect[3];
  ar_image view;
  if (x1 - x0 < 5 || y1 - y0 < 5 || ar_image_crop(&view, gray, x0, y0, x1 - x0, y1 - y0)) return AR_EINVAL;
  int rc = ar_detect(d, &view, out, max, count);
  for (int i = 0; i < *count && i < max; i++)
    for (int k = 0; k < 4; k++) out[i].corners[k][0] += x0, out[i].corners[k][1] += y0;
  return rc;
}

/* >>detection with the board in mind -------------------------------------------------------------- */

/* Detect and pose at the detector's decimation now. */
static int detect_and_pose(ar_detector *d, const ar_image *gray, const ar_board *b, const ar_camera *cam,
                           ar_detection *det, int max, int *n, ar_board_pose *pose) {
  int rc = ar_detect(d, gray, det, max, n);
  if (rc) *n = 0;
  if (*n > max) *n = max;
  ar_board_estimate_pose(b, cam, det, *n, 0, pose);
  return rc;
}

int ar_detect_board(ar_detector *d, const ar_image *gray, const ar_board *b, const ar_camera *cam, ar_detection *det,
                    int max, int *n, ar_board_pose *pose, int *unseen) {
  *unseen = 0;
  int rc = detect_and_pose(d, gray, b, cam, det, max, n, pose);
  if (rc || !pose->valid) return rc;
  ar_board_tags_in_view(b, cam, &pose->T_cam_board, det, *n, unseen);
  float decimate = d->td->quad_decimate;
  if (*unseen == 0 || decimate <= 1) return AR_OK;
  /* a tag of the board in view was missed: once more at full resolution, kept if it finds more */
  ar_detection *again = malloc(sizeof *again * (size_t)max);
  if (!again) return AR_OK;
  int m = 0;
  ar_board_pose p2;
  d->td->quad_decimate = 1;
  int rc2 = detect_and_pose(d, gray, b, cam, again, max, &m, &p2);
  d->td->quad_decimate = decimate;
  int missed = *unseen;
  if (!rc2 && m > *n && p2.valid) {
    ar_log(AR_LOG_INFO, "tags: %d of the board's tags in view missed at decimation %g; %d tags at full resolution", missed,
           (double)decimate, m);
    memcpy(det, again, sizeof *det * (size_t)m);
    *n = m, *pose = p2;
    ar_board_tags_in_view(b, cam, &pose->T_cam_board, det, *n, unseen);
  }
  free(again);
  return AR_OK;
}
