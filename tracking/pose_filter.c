/* The pose over time: IPPE's ambiguity resolved by the expected pose, a One-Euro filter on SE(3),
 * and the states tracking, lost, reacquired. */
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

/* Of the two IPPE solutions, the one nearer the expected pose when their errors are alike. */
static const ar_pose *choose(const ar_pose_tracker *t, const ar_board_pose *m, bool *by_prior) {
  *by_prior = false;
  if (m->n_solutions < 2 || !t->have || m->alternative_rms_px > 3 * m->rms_px + 0.5) return &m->T_cam_board;
  double a = ar_pose_rotation_angle(&t->filtered, &m->T_cam_board);
  double b = ar_pose_rotation_angle(&t->filtered, &m->alternative);
  if (b < a) {
    *by_prior = true;
    return &m->alternative;
  }
  return &m->T_cam_board;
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
    t->speed[0] = t->speed[1] = 0;
    t->have = true;
  } else {
    double dt = fmax(1e-4, (double)(t_ns - t->last_t_ns) * 1e-9);
    double fmin_hz = t->min_cutoff_hz > 0 ? t->min_cutoff_hz : 1.0;
    double beta_t = t->beta_t > 0 ? t->beta_t : 50, beta_r = t->beta_r > 0 ? t->beta_r : 5;
    /* the innovation: translation step and rotation step (in the filtered frame) */
    ar_pose inv, delta;
    ar_pose_inverse(&inv, &t->filtered);
    ar_pose_compose(&delta, &inv, raw);
    double rv[3], dtr[3];
    ar_pose_to_rvec(&delta, rv);
    for (int i = 0; i < 3; i++) dtr[i] = raw->t[i] - t->filtered.t[i];
    double v[2] = {sqrt(dtr[0] * dtr[0] + dtr[1] * dtr[1] + dtr[2] * dtr[2]) / dt,
                   sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]) / dt};
    double a_d = alpha(5.0, dt); /* the speed's own cut-off: 5 Hz */
    for (int k = 0; k < 2; k++) t->speed[k] += a_d * (v[k] - t->speed[k]);
    double a_t = alpha(fmin_hz + beta_t * t->speed[0], dt), a_r = alpha(fmin_hz + beta_r * t->speed[1], dt);
    /* weight by the measurement's own uncertainty: var0 / (var0 + var) */
    double s_r = (t->sigma_r_deg > 0 ? t->sigma_r_deg : 1.0) * M_PI / 180, s_t = t->sigma_t_m > 0 ? t->sigma_t_m : 0.002;
    double var_r = (m->covariance[0] + m->covariance[7] + m->covariance[14]) / 3;
    double var_t = (m->covariance[21] + m->covariance[28] + m->covariance[35]) / 3;
    if (isfinite(var_r) && var_r > 0) a_r *= s_r * s_r / (s_r * s_r + var_r);
    if (isfinite(var_t) && var_t > 0) a_t *= s_t * s_t / (s_t * s_t + var_t);
    double step[3] = {a_r * rv[0], a_r * rv[1], a_r * rv[2]};
    ar_pose rot;
    ar_pose_from_rvec(&rot, step, NULL);
    double keep_t[3];
    for (int i = 0; i < 3; i++) keep_t[i] = t->filtered.t[i] + a_t * dtr[i];
    ar_pose_compose(&t->filtered, &t->filtered, &rot);
    memcpy(t->filtered.t, keep_t, sizeof keep_t);
    if (t->state == AR_TRACK_REACQUIRED) t->state = AR_TRACK_TRACKING;
  }
  t->last_t_ns = t->last_seen_ns = t_ns;
  out->state = t->state;
  out->filtered = t->filtered;
}
