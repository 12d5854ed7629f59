/* The probe's calibration file, and the measurements behind its radiometric scale: white points of
 * the board's paper and the radiance a camera sees there. */
#include "arcalib.h"

#include <math.h>
#include <string.h>

int ar_probe_calib_write(const char *path, const ar_probe_calib *c) {
  double R[9], t[3], frames = c->frames, rms = c->rms_px, sdeg = c->spread_deg, sm = c->spread_m;
  double scale[3], spread[3], samples = c->scale_samples;
  memcpy(R, c->T_board_probe.R, sizeof R);
  memcpy(t, c->T_board_probe.t, sizeof t);
  memcpy(scale, c->scale, sizeof scale);
  memcpy(spread, c->scale_spread, sizeof spread);
  ar_cv_named_matrix m[] = {
      {"R_board_probe", 3, 3, R, false, false},      {"t_board_probe", 3, 1, t, false, false},
      {"frames", 1, 1, &frames, false, false},        {"avg_reprojection_error", 1, 1, &rms, false, false},
      {"spread_deg", 1, 1, &sdeg, false, false},      {"spread_m", 1, 1, &sm, false, false},
      {"radiometric_scale", 1, 3, scale, false, false}, {"radiometric_scale_spread", 1, 3, spread, false, false},
      {"radiometric_samples", 1, 1, &samples, false, false},
  };
  int n = c->has_scale ? 9 : 6;
  return ar_cv_write_matrices(path, m, n, "arlux calib probe");
}

int ar_probe_calib_read(const char *path, ar_probe_calib *c) {
  memset(c, 0, sizeof *c);
  double frames = 0, samples = 0;
  ar_cv_named_matrix m[] = {
      {"R_board_probe", 3, 3, c->T_board_probe.R, false, false},
      {"t_board_probe", 3, 1, c->T_board_probe.t, false, false},
      {"frames", 1, 1, &frames, true, false},
      {"avg_reprojection_error", 1, 1, &c->rms_px, true, false},
      {"spread_deg", 1, 1, &c->spread_deg, true, false},
      {"spread_m", 1, 1, &c->spread_m, true, false},
      {"radiometric_scale", 1, 3, c->scale, true, false},
      {"radiometric_scale_spread", 1, 3, c->scale_spread, true, false},
      {"radiometric_samples", 1, 1, &samples, true, false},
  };
  int rc = ar_cv_read_matrices(path, m, 9);
  if (rc) return rc;
  c->frames = (int)frames, c->scale_samples = (int)samples;
  if (!ar_pose_is_valid(&c->T_board_probe, 1e-6)) {
    ar_log(AR_LOG_ERROR, "%s: key 'R_board_probe' is not a rotation (R^T R = I, det +1 within 1e-6)", path);
    return AR_EFORMAT;
  }
  c->has_scale = m[6].found;
  for (int k = 0; c->has_scale && k < 3; k++)
    if (!(c->scale[k] > 0)) {
      ar_log(AR_LOG_ERROR, "%s: key 'radiometric_scale' must hold three values > 0", path);
      return AR_EFORMAT;
    }
  return AR_OK;
}

/* True when (x, y) lies within margin of tag i's black square (in the tag's own rotated frame). */
static bool near_tag(const ar_board_tag *tag, double x, double y, double margin) {
  double dx = x - tag->center[0], dy = y - tag->center[1];
  double c = cos(tag->rotation), s = sin(tag->rotation);
  double u = c * dx + s * dy, v = -s * dx + c * dy, h = tag->size / 2 + margin;
  return fabs(u) <= h && fabs(v) <= h;
}

static bool is_white(const ar_board *b, double x, double y) {
  for (int i = 0; i < b->n_tags; i++)
    if (near_tag(&b->tags[i], x, y, 0.1 * b->tags[i].size)) return false;
  return true;
}

static bool already_listed(double (*points)[3], int n, double x, double y) {
  for (int i = 0; i < n; i++)
    if (fabs(points[i][0] - x) < 1e-3 && fabs(points[i][1] - y) < 1e-3) return true;
  return false;
}

int ar_board_white_points(const ar_board *b, double (*points)[3], int max) {
  int n = 0;
  for (int i = 0; i < b->n_tags; i++)
    for (int j = i + 1; j < b->n_tags && n < max; j++) {
      const ar_board_tag *a = &b->tags[i], *c = &b->tags[j];
      double dx = c->center[0] - a->center[0], dy = c->center[1] - a->center[1];
      if (sqrt(dx * dx + dy * dy) > 2 * fmax(a->size, c->size)) continue;
      double x = a->center[0] + dx / 2, y = a->center[1] + dy / 2;
      if (!is_white(b, x, y) || already_listed(points, n, x, y)) continue;
      points[n][0] = x, points[n][1] = y, points[n][2] = 0;
      n++;
    }
  return n;
}

int ar_linearise(const ar_image *in, const ar_response *r, double seconds, ar_image *out) {
  if (!in || !r || !out || in->format != AR_PIX_RGB8 || out->format != AR_PIX_RGBF || in->width != out->width ||
      in->height != out->height || !(seconds > 0))
    return AR_EINVAL;
  for (int y = 0; y < in->height; y++) {
    const uint8_t *src = ar_image_at(in, 0, y);
    float *dst = ar_image_at(out, 0, y);
    for (int x = 0; x < 3 * in->width; x++) {
      int z = src[x];
      dst[x] = z <= 6 || z >= 249 ? -1.0f : (float)(r->exposure[x % 3][z] / seconds);
    }
  }
  return AR_OK;
}

bool ar_board_point_radiance(const ar_camera *cam, const ar_pose *T, const ar_image *rgbf, const double point[3],
                             double rgb[3]) {
  double p[3], px[2];
  ar_pose_apply(T, point, p);
  if (ar_camera_project(cam, p, px)) return false;
  int cx = (int)lround(px[0]), cy = (int)lround(px[1]);
  if (cx < 1 || cy < 1 || cx >= rgbf->width - 1 || cy >= rgbf->height - 1) return false;
  for (int c = 0; c < 3; c++) {
    double lo = INFINITY, hi = 0, sum = 0;
    for (int dy = -1; dy <= 1; dy++)
      for (int dx = -1; dx <= 1; dx++) {
        double v = ((const float *)ar_image_at(rgbf, cx + dx, cy + dy))[c];
        if (!(v > 0)) return false;
        lo = fmin(lo, v), hi = fmax(hi, v), sum += v;
      }
    if (hi > 1.2 * lo) return false;
    rgb[c] = sum / 9;
  }
  return true;
}
