/* A tag found again in a perspective view aimed at it through the camera's model: where a fisheye
 * bends the tag's edges, the detector's straight-line fits put the corners off by a fraction of a
 * pixel (outwards, 0.14 px on average on noiseless synthetic fisheye views); in the rectified view
 * the edges are straight again. */
#include "tracking_internal.h"

#include <math.h>
#include <string.h>

void tracking_rotation_to_axis(const double m[3], double R[9]) {
  double ref[3] = {0, 1, 0};
  if (fabs(m[1]) > 0.9) ref[1] = 0, ref[0] = 1;
  double x[3] = {ref[1] * m[2] - ref[2] * m[1], ref[2] * m[0] - ref[0] * m[2], ref[0] * m[1] - ref[1] * m[0]};
  double nx = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
  for (int k = 0; k < 3; k++) x[k] /= nx;
  double y[3] = {m[1] * x[2] - m[2] * x[1], m[2] * x[0] - m[0] * x[2], m[0] * x[1] - m[1] * x[0]};
  for (int k = 0; k < 3; k++) R[k] = x[k], R[3 + k] = y[k], R[6 + k] = m[k];
}

/* Bilinear grey value at (x, y) (OpenCV's convention); white outside. */
static double sample(const ar_image *g, double x, double y) {
  int x0 = (int)floor(x), y0 = (int)floor(y);
  if (x0 < 0 || y0 < 0 || x0 + 1 >= g->width || y0 + 1 >= g->height) return 255;
  double fx = x - x0, fy = y - y0;
  const uint8_t *a = ar_image_at(g, x0, y0), *b = ar_image_at(g, x0, y0 + 1);
  return (a[0] * (1 - fx) + a[1] * fx) * (1 - fy) + (b[0] * (1 - fx) + b[1] * fx) * fy;
}

/* The virtual pinhole view: axis rotation R (camera -> view), focal f, centre c. */
typedef struct view {
  double R[9], f, c;
  int size;
} view;

/* Patch pixel (u, v) to the camera's pixel. */
static int to_camera(const ar_camera *cam, const view *v, double u, double w, double px[2]) {
  double a = (u - v->c) / v->f, b = (w - v->c) / v->f, r[3];
  for (int i = 0; i < 3; i++) r[i] = a * v->R[i] + b * v->R[3 + i] + v->R[6 + i];
  return ar_camera_project(cam, r, px);
}

/* Aimed at the corners' mean ray, at the tag's own scale, big enough for its white border. */
static int make_view(const ar_camera *cam, const ar_detection *d, view *v) {
  double ray[4][3], mean[3] = {0, 0, 0};
  for (int c = 0; c < 4; c++) {
    if (ar_camera_unproject(cam, d->corners[c], ray[c])) return AR_EDOMAIN;
    double n = sqrt(ray[c][0] * ray[c][0] + ray[c][1] * ray[c][1] + ray[c][2] * ray[c][2]);
    for (int i = 0; i < 3; i++) ray[c][i] /= n, mean[i] += ray[c][i];
  }
  double n = sqrt(mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]);
  for (int i = 0; i < 3; i++) mean[i] /= n;
  tracking_rotation_to_axis(mean, v->R);
  double pixels = 0, radians = 0, half = 0;
  for (int c = 0; c < 4; c++) {
    const double *p = d->corners[c], *q = d->corners[(c + 1) % 4], *r = ray[c], *s = ray[(c + 1) % 4];
    pixels += hypot(q[0] - p[0], q[1] - p[1]);
    radians += acos(fmin(1, r[0] * s[0] + r[1] * s[1] + r[2] * s[2]));
  }
  if (!(radians > 0)) return AR_EDOMAIN;
  v->f = 2 * pixels / radians; /* twice the tag's own scale: the detector's steps finer */
  for (int c = 0; c < 4; c++) {
    const double *R = v->R, *r = ray[c];
    double z = R[6] * r[0] + R[7] * r[1] + R[8] * r[2];
    if (z < 0.1) return AR_EDOMAIN;
    half = fmax(half, fmax(fabs(v->f * (R[0] * r[0] + R[1] * r[1] + R[2] * r[2]) / z),
                           fabs(v->f * (R[3] * r[0] + R[4] * r[1] + R[5] * r[2]) / z)));
  }
  v->size = 2 * (int)ceil(1.6 * half) + 1;
  if (v->size < 25) v->size = 25;
  if (v->size > 2048) return AR_ERANGE;
  v->c = (v->size - 1) / 2.0;
  return AR_OK;
}

int ar_detect_rectified(ar_detector *det, const ar_camera *cam, const ar_image *gray, ar_detection *d) {
  if (!det || !cam || !gray || gray->format != AR_PIX_GRAY8 || !d) return AR_EINVAL;
  view v;
  int rc = make_view(cam, d, &v);
  if (rc) return rc;
  ar_image patch;
  if ((rc = ar_image_alloc(&patch, AR_PIX_GRAY8, v.size, v.size))) return rc;
  for (int y = 0; y < v.size; y++) {
    uint8_t *row = ar_image_at(&patch, 0, y);
    for (int x = 0; x < v.size; x++) {
      double px[2];
      row[x] = (uint8_t)lrint(to_camera(cam, &v, x, y, px) ? 255 : sample(gray, px[0], px[1]));
    }
  }
  ar_detection found[8];
  int n = 0;
  rc = ar_detect(det, &patch, found, 8, &n);
  ar_image_free(&patch);
  if (rc) return rc;
  for (int k = 0; k < n && k < 8; k++) {
    if (found[k].id != d->id) continue;
    double corners[4][2];
    for (int c = 0; c < 4; c++)
      if (to_camera(cam, &v, found[k].corners[c][0], found[k].corners[c][1], corners[c])) return AR_EDOMAIN;
    for (int c = 0; c < 4; c++) /* the same tag: each corner within 2 px of where it was */
      if (hypot(corners[c][0] - d->corners[c][0], corners[c][1] - d->corners[c][1]) > 2) return AR_ENOTFOUND;
    memcpy(d->corners, corners, sizeof corners);
    d->hamming = found[k].hamming, d->margin = found[k].margin;
    return AR_OK;
  }
  return AR_ENOTFOUND;
}
