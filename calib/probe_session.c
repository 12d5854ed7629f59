/* `arlux calib probe`'s work on a session: the probe's pose from its own frames of the board, then
 * the radiometric scale from the board's white paper seen by both cameras. */
#include "calib_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* >>the pose --------------------------------------------------------------------------------- */

typedef struct pose_list {
  int n, cap;
  ar_pose *T_board_probe;
  double *weight, rms_sum;
} pose_list;

static int push_pose(pose_list *p, const ar_board_pose *bp) {
  if (p->n == p->cap) {
    int cap = p->cap ? 2 * p->cap : 64;
    ar_pose *T = realloc(p->T_board_probe, cap * sizeof *T);
    if (!T) return AR_ENOMEM;
    p->T_board_probe = T;
    double *w = realloc(p->weight, cap * sizeof *w);
    if (!w) return AR_ENOMEM;
    p->weight = w, p->cap = cap;
  }
  ar_pose_inverse(&p->T_board_probe[p->n], &bp->T_cam_board);
  p->weight[p->n] = bp->tags;
  p->rms_sum += bp->rms_px;
  p->n++;
  return AR_OK;
}

static int probe_poses(const ar_probe_calib_desc *d, ar_detector *det, pose_list *poses) {
  calib_stream s = {0};
  int rc = calib_stream_open(&s, d->session, d->probe_stream);
  ar_image gray = {0};
  ar_recorded_frame f;
  bool known;
  int min_tags = d->min_tags > 0 ? d->min_tags : 2;
  while (!rc && (rc = calib_stream_next(&s, 1, AR_PIX_GRAY8, &gray, &f, &known)) == AR_OK) {
    ar_detection found[256];
    int n = 0;
    if (ar_detect(det, &gray, found, 256, &n)) n = 0;
    ar_board_pose bp;
    ar_board_estimate_pose(d->board, d->probe_camera, found, n < 256 ? n : 256, 0, &bp);
    if (bp.valid && bp.tags >= min_tags) rc = push_pose(poses, &bp);
  }
  calib_stream_close(&s);
  ar_image_free(&gray);
  return rc == AR_EOF ? AR_OK : rc;
}

/* >>the radiometric scale ------------------------------------------------------------------ */

/* The white points' radiance in the frames of one stream: rgb[frame][point][channel], NaN where
 * the point was not seen well. */
typedef struct readings {
  int n, cap, points;
  int64_t *t_ns;
  double *rgb;
} readings;

static double *reading_row(readings *r, int64_t t_ns) {
  if (r->n == r->cap) {
    int cap = r->cap ? 2 * r->cap : 64;
    int64_t *t = realloc(r->t_ns, cap * sizeof *t);
    if (!t) return NULL;
    r->t_ns = t;
    double *v = realloc(r->rgb, (size_t)cap * r->points * 3 * sizeof *v);
    if (!v) return NULL;
    r->rgb = v, r->cap = cap;
  }
  r->t_ns[r->n] = t_ns;
  return r->rgb + (size_t)r->n++ * r->points * 3;
}

typedef struct white_paper {
  int n;
  double (*points)[3];
} white_paper;

/* One stream's readings. T_cam_board: fixed (the probe), or NULL to take each frame's board pose. */
static int read_stream(const ar_probe_calib_desc *d, const char *name, const ar_camera *cam, const ar_pose *T_fixed,
                       const ar_response *response, ar_detector *det, const white_paper *w, readings *out) {
  calib_stream s = {0};
  int rc = calib_stream_open(&s, d->session, name);
  ar_image rgb = {0}, gray = {0}, lin = {0};
  ar_recorded_frame f;
  bool known;
  int settle = d->settle_frames > 0 ? d->settle_frames : 8;
  while (!rc && (rc = calib_stream_next(&s, settle, AR_PIX_RGB8, &rgb, &f, &known)) == AR_OK) {
    if (!known) continue;
    if (!lin.data && (rc = ar_image_alloc(&lin, AR_PIX_RGBF, rgb.width, rgb.height))) break;
    if (lin.width != rgb.width || lin.height != rgb.height) continue;
    ar_pose T;
    if (T_fixed) {
      T = *T_fixed;
    } else {
      ar_board_pose bp;
      ar_detection found[256];
      int n = 0;
      ar_image_free(&gray);
      bool degraded;
      if (ar_frame_decode(s.info->pixel_format, rgb.width, rgb.height, 0, f.bytes, f.size, AR_PIX_GRAY8, &gray, &degraded) ||
          ar_detect(det, &gray, found, 256, &n))
        n = 0;
      ar_board_estimate_pose(d->board, cam, found, n < 256 ? n : 256, 0, &bp);
      if (!bp.valid || bp.tags < 2) continue;
      T = bp.T_cam_board;
    }
    ar_linearise(&rgb, response, f.meta.exposure_us * 1e-6, &lin);
    double *row = reading_row(out, f.meta.t_ns);
    if (!row) {
      rc = AR_ENOMEM;
      break;
    }
    for (int i = 0; i < w->n; i++)
      if (!ar_board_point_radiance(cam, &T, &lin, w->points[i], row + 3 * i)) row[3 * i] = NAN;
  }
  calib_stream_close(&s);
  ar_image_free(&rgb);
  ar_image_free(&gray);
  ar_image_free(&lin);
  return rc == AR_EOF ? AR_OK : rc;
}

static int compare_doubles(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double median(double *v, int n) {
  qsort(v, n, sizeof *v, compare_doubles);
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

/* Ratios L_scene / L_probe of every point seen in a scene frame and its probe frame (nearest in
 * time, within the limit), their median per channel and relative MAD. */
static int scale_from(const readings *scene, const readings *probe, int64_t max_pair_ns, ar_probe_calib *out) {
  size_t cap = (size_t)scene->n * scene->points + 1;
  double *ratio[3] = {malloc(cap * sizeof(double)), malloc(cap * sizeof(double)), malloc(cap * sizeof(double))};
  int n = 0, rc = ratio[0] && ratio[1] && ratio[2] ? AR_OK : AR_ENOMEM;
  for (int i = 0; !rc && i < scene->n; i++) {
    int j = ar_nearest_in_time(probe->t_ns, probe->n, scene->t_ns[i]);
    if (j < 0 || llabs(probe->t_ns[j] - scene->t_ns[i]) > max_pair_ns) continue;
    const double *a = scene->rgb + (size_t)i * scene->points * 3, *b = probe->rgb + (size_t)j * probe->points * 3;
    for (int p = 0; p < scene->points; p++) {
      if (isnan(a[3 * p]) || isnan(b[3 * p])) continue;
      for (int c = 0; c < 3; c++) ratio[c][n] = a[3 * p + c] / b[3 * p + c];
      n++;
    }
  }
  out->scale_samples = n;
  out->has_scale = !rc && n > 0;
  for (int c = 0; out->has_scale && c < 3; c++) {
    out->scale[c] = median(ratio[c], n);
    for (int k = 0; k < n; k++) ratio[c][k] = fabs(ratio[c][k] - out->scale[c]);
    out->scale_spread[c] = median(ratio[c], n) / out->scale[c];
  }
  for (int c = 0; c < 3; c++) free(ratio[c]);
  return rc;
}

static int radiometric_scale(const ar_probe_calib_desc *d, ar_detector *det, ar_probe_calib *out) {
  white_paper w = {0, malloc(AR_WHITE_POINTS_MAX * sizeof *w.points)};
  if (!w.points) return AR_ENOMEM;
  w.n = ar_board_white_points(d->board, w.points, AR_WHITE_POINTS_MAX);
  readings scene = {.points = w.n}, probe = {.points = w.n};
  ar_pose T_probe_board;
  ar_pose_inverse(&T_probe_board, &out->T_board_probe);
  int rc = w.n ? AR_OK : AR_ENOTFOUND;
  if (!rc) rc = read_stream(d, d->probe_stream, d->probe_camera, &T_probe_board, d->probe_response, det, &w, &probe);
  if (!rc) rc = read_stream(d, d->scene_stream, d->scene_camera, NULL, d->scene_response, det, &w, &scene);
  int64_t max_pair_ns = (int64_t)((d->max_pair_ms > 0 ? d->max_pair_ms : 50) * 1e6);
  if (!rc) rc = scale_from(&scene, &probe, max_pair_ns, out);
  if (!rc && !out->has_scale)
    ar_log(AR_LOG_WARN, "%s: no white paper seen well by both cameras in frames of known exposure (%d scene, "
                        "%d probe): no radiometric scale", d->session, scene.n, probe.n);
  free(scene.t_ns), free(scene.rgb), free(probe.t_ns), free(probe.rgb), free(w.points);
  return rc;
}

/* >>the level fallback --------------------------------------------------------------------- */

typedef struct level_sums {
  double cos_sum, sin_sum, centre[3], sq[3];
  double yaw[4096];
  int n;
} level_sums;

/* Of the tag's two IPPE poses, the one whose normal is nearest the board's: the tag lies on the table. */
static bool tag_on_board(const ar_board *tag_board, const ar_camera *cam, const ar_detection *det, const ar_pose *T_cam_board,
                         ar_pose *T_board_tag) {
  ar_board_pose tp;
  ar_board_estimate_pose(tag_board, cam, det, 1, 0, &tp);
  if (!tp.valid) return false;
  ar_pose T_board_cam, candidate;
  ar_pose_inverse(&T_board_cam, T_cam_board);
  ar_pose_compose(T_board_tag, &T_board_cam, &tp.T_cam_board);
  if (tp.n_solutions > 1) {
    ar_pose_compose(&candidate, &T_board_cam, &tp.alternative);
    if (candidate.R[8] > T_board_tag->R[8]) *T_board_tag = candidate;
  }
  return T_board_tag->R[8] > 0.95; /* within 18 degrees of level */
}

static void add_level_view(level_sums *s, const ar_pose *T_board_tag, double half) {
  double yaw = atan2(T_board_tag->R[3], T_board_tag->R[0]), c[3], centre_local[3] = {half, half, 0};
  ar_pose_apply(T_board_tag, centre_local, c);
  s->cos_sum += cos(yaw), s->sin_sum += sin(yaw);
  if (s->n < 4096) s->yaw[s->n] = yaw;
  for (int k = 0; k < 3; k++) s->centre[k] += c[k], s->sq[k] += c[k] * c[k];
  s->n++;
}

static int level_pose(const ar_probe_calib_desc *d, ar_detector *det, ar_probe_calib *out) {
  ar_board *tag_board = malloc(sizeof *tag_board);
  level_sums *s = calloc(1, sizeof *s);
  int rc = tag_board && s ? AR_OK : AR_ENOMEM;
  if (!rc) rc = ar_board_make_grid(tag_board, d->board->family, d->board->border_bits, 1, 1, d->tag_size, 0, d->tag_id);
  calib_stream st = {0};
  if (!rc) rc = calib_stream_open(&st, d->session, d->scene_stream);
  ar_image gray = {0};
  ar_recorded_frame f;
  bool known;
  while (!rc && (rc = calib_stream_next(&st, 1, AR_PIX_GRAY8, &gray, &f, &known)) == AR_OK) {
    ar_detection found[256];
    int n = 0, tag = -1;
    if (ar_detect(det, &gray, found, 256, &n)) n = 0;
    n = n < 256 ? n : 256;
    for (int i = 0; i < n; i++)
      if (found[i].id == d->tag_id) tag = i;
    ar_board_pose bp;
    ar_board_estimate_pose(d->board, d->scene_camera, found, n, 0, &bp);
    ar_pose T_board_tag;
    if (tag >= 0 && bp.valid && bp.tags >= 2 && tag_on_board(tag_board, d->scene_camera, &found[tag], &bp.T_cam_board, &T_board_tag))
      add_level_view(s, &T_board_tag, d->tag_size / 2);
  }
  if (!rc || rc == AR_EOF) rc = AR_OK;
  calib_stream_close(&st);
  ar_image_free(&gray);
  if (!rc && s->n == 0) {
    ar_log(AR_LOG_ERROR, "%s: no scene frame sees both the board and tag %d", d->session, d->tag_id);
    rc = AR_ENOTFOUND;
  }
  if (!rc) {
    double yaw = atan2(s->sin_sum, s->cos_sum), rv[3] = {0, 0, yaw}, t[3], var = 0, dev = 0;
    for (int k = 0; k < 3; k++) t[k] = s->centre[k] / s->n, var += s->sq[k] / s->n - t[k] * t[k];
    t[2] += d->lens_height;
    ar_pose_from_rvec(&out->T_board_probe, rv, t);
    for (int i = 0; i < s->n && i < 4096; i++) {
      double e = remainder(s->yaw[i] - yaw, 2 * M_PI);
      dev += e * e / (s->n < 4096 ? s->n : 4096);
    }
    out->frames = s->n, out->spread_deg = sqrt(dev) * 180 / M_PI, out->spread_m = sqrt(fmax(0, var));
  }
  free(tag_board), free(s);
  return rc;
}

int ar_probe_calibrate_session(const ar_probe_calib_desc *desc, ar_probe_calib *out) {
  memset(out, 0, sizeof *out);
  if (!desc || !desc->session || !desc->board || !desc->probe_camera ||
      (desc->probe_response && (!desc->scene_response || !desc->scene_camera)))
    return AR_EINVAL;
  ar_probe_calib_desc d = *desc;
  if (!d.probe_stream) d.probe_stream = "probe";
  if (!d.scene_stream) d.scene_stream = "scene";
  ar_detector *det;
  ar_detector_desc dd = {.family = d.board->family[0] ? d.board->family : NULL, .border_bits = d.board->border_bits,
                         .decimate = 1};
  int rc = ar_detector_create(&det, &dd);
  if (rc) return rc;
  if (d.level) {
    rc = d.scene_camera && d.tag_size > 0 ? level_pose(&d, det, out) : AR_EINVAL;
    if (!rc && d.probe_response) rc = radiometric_scale(&d, det, out);
    ar_detector_destroy(det);
    return rc;
  }
  pose_list poses = {0};
  rc = probe_poses(&d, det, &poses);
  if (!rc && poses.n == 0) {
    ar_log(AR_LOG_ERROR, "%s: the probe sees the board (%d tags or more) in none of its frames", d.session,
           d.min_tags > 0 ? d.min_tags : 2);
    rc = AR_ENOTFOUND;
  }
  double spread_rad = 0;
  if (!rc) rc = ar_pose_mean(poses.T_board_probe, poses.weight, poses.n, &out->T_board_probe, &spread_rad, &out->spread_m);
  if (!rc) {
    out->frames = poses.n;
    out->rms_px = poses.rms_sum / poses.n;
    out->spread_deg = spread_rad * 180 / M_PI;
  }
  if (!rc && d.probe_response) rc = radiometric_scale(&d, det, out);
  free(poses.T_board_probe);
  free(poses.weight);
  ar_detector_destroy(det);
  return rc;
}
