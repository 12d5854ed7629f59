/* The pose over time: IPPE's ambiguity resolved by the expected pose, a One-Euro filter on SE(3)
 * driven by the image speed at the object's points, and the states tracking, lost, reacquired. */
#include "artracking.h"

#include <math.h>
#include <string.h>

const char *ar_track_state_name(enum ar_track_state s) {
  switch (s) {
  case AR_TRACK_TRACKING: return "tracking";
  case AR_TRACK_LOST: return "lost";
  case AR_TRACK_REACQUIRED: return "reacquired";
  default: return "none";
  }
}

/* The smoothing factor of a first-order low-pass at cut-off fc for a step dt. */
static double alpha(double fc, double dt) {
  double tau = 1 / (2 * M_PI * fc);
  return 1 / (1 + tau / dt);
}

const char *ar_pose_filter_name(enum ar_pose_filter f) { return f == AR_POSE_FILTER_NONE ? "none" : "adaptive"; }

bool ar_pose_filter_parse(const char *name, enum ar_pose_filter *out) {
  if (strcmp(name, "adaptive") == 0) *out = AR_POSE_FILTER_ADAPTIVE;
  else if (strcmp(name, "none") == 0) *out = AR_POSE_FILTER_NONE;
  else return false;
  return true;
}

void ar_pose_tracker_init(ar_pose_tracker *t, const ar_camera *cam, const ar_board *board, enum ar_pose_filter filter) {
  memset(t, 0, sizeof *t);
  t->filter = filter;
  if (cam && cam->fx > 0 && cam->fy > 0) t->focal_px = 0.5 * (cam->fx + cam->fy);
  if (!board || board->n_tags < 1) return;
  double b[4];
  ar_board_bounds(board, b);
  for (int k = 0; k < AR_POSE_TRACKER_POINTS; k++) {
    t->points[k][0] = b[k & 1 ? 2 : 0], t->points[k][1] = b[k & 2 ? 3 : 1], t->points[k][2] = k & 4 ? 0.1 : 0;
  }
  t->n_points = AR_POSE_TRACKER_POINTS;
}

#define NOISE_REACH 1        /* motion within this many of the measurement's own sigmas (px) is taken for noise */
#define AMBIGUITY_HOLD_S 2.0 /* how long an ambiguous single tag's spread is remembered (its time constant) */

/* The default points: a 20 cm cube centred on the board's origin. */
static const double *point_of(const ar_pose_tracker *t, int k, double cube[3]) {
  if (t->n_points > 0) return t->points[k];
  for (int i = 0; i < 3; i++) cube[i] = k >> i & 1 ? 0.1 : -0.1;
  return cube;
}

double ar_pose_tracker_image_distance(const ar_pose_tracker *t, const ar_pose *a, const ar_pose *b) {
  double f = t->focal_px > 0 ? t->focal_px : 800, worst = 0;
  int n = t->n_points > 0 ? t->n_points : 8;
  for (int k = 0; k < n; k++) {
    double cube[3], pa[3], pb[3];
    const double *p = point_of(t, k, cube);
    ar_pose_apply(a, p, pa);
    ar_pose_apply(b, p, pb);
    if (pa[2] < 1e-3 || pb[2] < 1e-3) return INFINITY; /* behind the camera: as far as it gets */
    double du = f * (pa[0] / pa[2] - pb[0] / pb[2]), dv = f * (pa[1] / pa[2] - pb[1] / pb[2]);
    worst = fmax(worst, sqrt(du * du + dv * dv));
  }
  return worst;
}

/* Whether IPPE's two solutions fit the corners alike. */
static bool ambiguous(const ar_board_pose *m) {
  return m->n_solutions >= 2 && m->alternative_rms_px <= 3 * m->rms_px + 0.5;
}

/* Of the two IPPE solutions, the one nearer the expected pose when their errors are alike. */
static const ar_pose *choose(const ar_pose_tracker *t, const ar_board_pose *m, bool *by_prior) {
  *by_prior = false;
  if (!ambiguous(m) || !t->have) return &m->T_cam_board;
  double a = ar_pose_rotation_angle(&t->filtered, &m->T_cam_board);
  double b = ar_pose_rotation_angle(&t->filtered, &m->alternative);
  if (b < a) {
    *by_prior = true;
    return &m->alternative;
  }
  return &m->T_cam_board;
}

/* How uncertain the measurement's covariance leaves the points in the image: the RMS (px) of the worst
 * point, through d p_cam = -[R p]x w + dt (the covariance's small rotation on the left, camera frame)
 * and a pinhole's Jacobian. Infinite where the covariance is. */
static double image_sigma(const ar_pose_tracker *t, const ar_pose *T, const double cov[36]) {
  for (int i = 0; i < 6; i++)
    if (!isfinite(cov[7 * i])) return INFINITY;
  double f = t->focal_px > 0 ? t->focal_px : 800, worst = 0;
  int n = t->n_points > 0 ? t->n_points : 8;
  for (int k = 0; k < n; k++) {
    double cube[3], rp[3], pc[3];
    ar_pose_rotate(T, point_of(t, k, cube), rp);
    for (int i = 0; i < 3; i++) pc[i] = rp[i] + T->t[i];
    if (pc[2] < 1e-3) return INFINITY;
    double Jc[2][3] = {{f / pc[2], 0, -f * pc[0] / (pc[2] * pc[2])}, {0, f / pc[2], -f * pc[1] / (pc[2] * pc[2])}};
    double D[3][3] = {{0, rp[2], -rp[1]}, {-rp[2], 0, rp[0]}, {rp[1], -rp[0], 0}}, var = 0;
    for (int r = 0; r < 2; r++) {
      double J[6];
      for (int c = 0; c < 3; c++) J[c] = Jc[r][0] * D[0][c] + Jc[r][1] * D[1][c] + Jc[r][2] * D[2][c], J[3 + c] = Jc[r][c];
      for (int a = 0; a < 6; a++)
        for (int b = 0; b < 6; b++) var += J[a] * cov[6 * a + b] * J[b];
    }
    worst = fmax(worst, var);
  }
  return isfinite(worst) ? sqrt(worst) : INFINITY;
}

/* Where the tags cannot tell IPPE's two solutions apart, their distance at the points, held with a
 * decay of AMBIGUITY_HOLD_S. */
static void remember_ambiguity(ar_pose_tracker *t, const ar_board_pose *m, double dt) {
  double split = ambiguous(m) ? ar_pose_tracker_image_distance(t, &m->T_cam_board, &m->alternative) : 0;
  t->ambiguity_px = fmax(isfinite(split) ? split : 0, t->ambiguity_px * exp(-dt / AMBIGUITY_HOLD_S));
}

/* One step of the filter towards the measurement (module comment in artracking.h). */
static void step_towards(ar_pose_tracker *t, const ar_board_pose *m, const ar_pose *raw, int64_t t_ns) {
  if (t->filter == AR_POSE_FILTER_NONE) {
    t->filtered = *raw;
    return;
  }
  double dt = fmax(1e-4, (double)(t_ns - t->last_t_ns) * 1e-9);
  double lag = t->lag_px > 0 ? t->lag_px : 0.1, still = t->still_px > 0 ? t->still_px : 0.1;
  double fmin_hz = t->min_cutoff_hz > 0 ? t->min_cutoff_hz : 0.3;
  /* where the tags cannot tell IPPE's two solutions apart, their distance is noise too, and stays so
   * for a while though some frames' two solutions happen to meet */
  remember_ambiguity(t, m, dt);
  t->noise_px = still + NOISE_REACH * image_sigma(t, raw, m->covariance) + t->ambiguity_px;
  double moved = fmax(0, ar_pose_tracker_image_distance(t, &t->filtered, raw) - t->noise_px);
  t->image_speed_px_s = isfinite(moved) ? moved / dt : INFINITY;
  double a = isfinite(moved) ? alpha(fmin_hz + t->image_speed_px_s / (2 * M_PI * lag), dt) : 1;
  ar_pose inv, delta, rot;
  ar_pose_inverse(&inv, &t->filtered);
  ar_pose_compose(&delta, &inv, raw);
  double rv[3], step[3], keep_t[3];
  ar_pose_to_rvec(&delta, rv);
  for (int i = 0; i < 3; i++) step[i] = a * rv[i], keep_t[i] = t->filtered.t[i] + a * (raw->t[i] - t->filtered.t[i]);
  ar_pose_from_rvec(&rot, step, NULL);
  ar_pose_compose(&t->filtered, &t->filtered, &rot);
  memcpy(t->filtered.t, keep_t, sizeof keep_t);
}

void ar_pose_track(ar_pose_tracker *t, const ar_board_pose *m, int64_t t_ns, ar_tracked_pose *out) {
  memset(out, 0, sizeof *out);
  double lost_after = (t->lost_after_s > 0 ? t->lost_after_s : 0.5) * 1e9;
  if (!m || !m->valid) {
    if (t->have && t_ns - t->last_seen_ns > lost_after) t->state = AR_TRACK_LOST, t->have = false;
    out->state = t->state == AR_TRACK_NONE ? AR_TRACK_NONE : (t->have ? t->state : AR_TRACK_LOST);
    if (t->have) out->filtered = t->filtered; /* the last good pose, briefly */
    return;
  }
  const ar_pose *raw = choose(t, m, &out->ambiguity_resolved_by_prior);
  out->raw = *raw;
  out->valid = true;
  if (!t->have) { /* first pose, or back after losing it */
    t->state = t->state == AR_TRACK_LOST ? AR_TRACK_REACQUIRED : AR_TRACK_TRACKING;
    t->filtered = *raw;
    t->image_speed_px_s = t->ambiguity_px = 0;
    remember_ambiguity(t, m, 0);
    t->have = true;
  } else {
    step_towards(t, m, raw, t_ns);
    if (t->state == AR_TRACK_REACQUIRED) t->state = AR_TRACK_TRACKING;
  }
  t->last_t_ns = t->last_seen_ns = t_ns;
  out->state = t->state;
  out->filtered = t->filtered;
}
