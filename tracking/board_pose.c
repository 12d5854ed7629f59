/* The board's pose from all corners seen: one PnP through the OpenCV bridge on corners undistorted
 * with the camera's own model, outlier tags dropped, a covariance from the Jacobian. */
#include "artracking.h"

#include <math.h>
#include <string.h>

#define MAX_POINTS (4 * 256)

typedef struct corner_set {
  int n;
  int tag_of[MAX_POINTS];        /* detection index of each point */
  double object[MAX_POINTS][3];  /* board frame */
  double pixel[MAX_POINTS][2];
  double normalised[MAX_POINTS][2];
} corner_set;

/* The corners of detections whose id is on the board and whose rays lie in front of the camera. */
static void gather(const ar_board *b, const ar_camera *cam, const ar_detection *det, int n,
                   const bool *dropped, corner_set *s) {
  s->n = 0;
  for (int i = 0; i < n && s->n + 4 <= MAX_POINTS; i++) {
    int t = ar_board_find(b, det[i].id);
    if (t < 0 || dropped[i]) continue;
    double obj[4][3], rays[4][3];
    ar_board_tag_corners(b, t, obj);
    bool ok = true;
    for (int k = 0; k < 4 && ok; k++) ok = ar_camera_unproject(cam, det[i].corners[k], rays[k]) == AR_OK && rays[k][2] > 0.05;
    if (!ok) continue;
    for (int k = 0; k < 4; k++) {
      memcpy(s->object[s->n], obj[k], sizeof obj[k]);
      memcpy(s->pixel[s->n], det[i].corners[k], sizeof s->pixel[0]);
      s->normalised[s->n][0] = rays[k][0] / rays[k][2];
      s->normalised[s->n][1] = rays[k][1] / rays[k][2];
      s->tag_of[s->n++] = i;
    }
  }
}

/* Squared reprojection error of point i (pixels^2), infinite when it does not project. */
static double residual2(const ar_camera *cam, const ar_pose *T, const corner_set *s, int i) {
  double p[3], px[2];
  ar_pose_apply(T, s->object[i], p);
  if (ar_camera_project(cam, p, px)) return INFINITY;
  double dx = px[0] - s->pixel[i][0], dy = px[1] - s->pixel[i][1];
  return dx * dx + dy * dy;
}

static double rms(const ar_camera *cam, const ar_pose *T, const corner_set *s) {
  double sum = 0;
  for (int i = 0; i < s->n; i++) sum += residual2(cam, T, s, i);
  return s->n ? sqrt(sum / s->n) : INFINITY;
}

/* Inverts a symmetric positive 6 x 6 matrix by Gauss-Jordan; false when singular. */
static bool invert6(double A[36], double out[36]) {
  double M[6][12];
  for (int r = 0; r < 6; r++)
    for (int c = 0; c < 12; c++) M[r][c] = c < 6 ? A[6 * r + c] : (c - 6 == r);
  for (int c = 0; c < 6; c++) {
    int p = c;
    for (int r = c + 1; r < 6; r++)
      if (fabs(M[r][c]) > fabs(M[p][c])) p = r;
    if (fabs(M[p][c]) < 1e-300) return false;
    for (int k = 0; k < 12; k++) {
      double t = M[c][k];
      M[c][k] = M[p][k], M[p][k] = t;
    }
    for (int r = 0; r < 6; r++) {
      if (r == c) continue;
      double f = M[r][c] / M[c][c];
      for (int k = 0; k < 12; k++) M[r][k] -= f * M[c][k];
    }
  }
  for (int r = 0; r < 6; r++)
    for (int c = 0; c < 6; c++) out[6 * r + c] = M[r][c + 6] / M[r][r];
  return true;
}

/* sigma^2 (J^T J)^-1, J the pixel residuals' derivatives by a small rotation (camera frame, on the
 * left: R' = exp(w) R) and the translation: d p_cam = -[R p]x w + dt, through the camera's own
 * analytic Jacobian. */
static void covariance(const ar_camera *cam, const ar_pose *T, const corner_set *s, double rms_px, double cov[36]) {
  double JtJ[36] = {0};
  for (int i = 0; i < s->n; i++) {
    double rp[3], pc[3], px[2], Jc[6], J[2][6];
    ar_pose_rotate(T, s->object[i], rp);
    for (int k = 0; k < 3; k++) pc[k] = rp[k] + T->t[k];
    if (ar_camera_project_jacobian(cam, pc, px, Jc)) continue;
    /* d p_cam / d w = -[rp]x = [[0, rz, -ry], [-rz, 0, rx], [ry, -rx, 0]] */
    double D[3][3] = {{0, rp[2], -rp[1]}, {-rp[2], 0, rp[0]}, {rp[1], -rp[0], 0}};
    for (int r = 0; r < 2; r++)
      for (int c = 0; c < 3; c++) {
        J[r][c] = Jc[3 * r] * D[0][c] + Jc[3 * r + 1] * D[1][c] + Jc[3 * r + 2] * D[2][c];
        J[r][3 + c] = Jc[3 * r + c];
      }
    for (int r = 0; r < 6; r++)
      for (int c = 0; c < 6; c++) JtJ[6 * r + c] += J[0][r] * J[0][c] + J[1][r] * J[1][c];
  }
  double dof = 2.0 * s->n - 6, sigma2 = dof > 0 ? rms_px * rms_px * 2 * s->n / dof : rms_px * rms_px;
  if (!invert6(JtJ, cov)) {
    for (int i = 0; i < 36; i++) cov[i] = i % 7 == 0 ? INFINITY : 0;
    return;
  }
  for (int i = 0; i < 36; i++) cov[i] *= sigma2;
}

/* The detection whose corners reproject worst, and that error (pixels). */
static int worst_tag(const ar_camera *cam, const ar_pose *T, const corner_set *s, double *err) {
  int worst = -1;
  *err = 0;
  for (int i = 0; i < s->n; i++) {
    double e = sqrt(residual2(cam, T, s, i));
    if (e > *err) *err = e, worst = s->tag_of[i];
  }
  return worst;
}

int ar_board_estimate_pose(const ar_board *b, const ar_camera *cam, const ar_detection *det, int n,
                           double outlier_px, ar_board_pose *out) {
  memset(out, 0, sizeof *out);
  if (!b || !cam || (!det && n) || n < 0 || ar_camera_validate(cam)) return AR_EINVAL;
  bool dropped[256] = {false};
  if (n > 256) n = 256;
  double limit_px = outlier_px > 0 ? outlier_px : 2.0;
  corner_set s; /* 60 KB on the stack: no allocation per frame */
  for (;;) {
    gather(b, cam, det, n, dropped, &s);
    if (s.n < 4) return AR_OK; /* no pose */
    ar_pose sol[2];
    int count = 0;
    if (ar_cv_solve_pnp(&s.object[0][0], &s.normalised[0][0], s.n, true, sol, &count) || count < 1) return AR_OK;
    double err[2] = {rms(cam, &sol[0], &s), count > 1 ? rms(cam, &sol[1], &s) : INFINITY};
    int best = err[1] < err[0] ? 1 : 0;
    double worst;
    int bad = worst_tag(cam, &sol[best], &s, &worst);
    int tags = s.n / 4;
    if (tags > 1 && bad >= 0 && worst > fmax(3 * err[best], limit_px)) {
      dropped[bad] = true;
      out->rejected++;
      continue;
    }
    out->T_cam_board = sol[best];
    out->rms_px = err[best];
    out->tags = tags;
    out->n_solutions = count;
    if (count > 1) out->alternative = sol[1 - best], out->alternative_rms_px = err[1 - best];
    out->valid = ar_pose_is_valid(&sol[best], 1e-6) && sol[best].t[2] > 0 && isfinite(err[best]);
    if (out->valid) covariance(cam, &sol[best], &s, err[best], out->covariance);
    return AR_OK;
  }
}

bool ar_board_predict_window(const ar_board *b, const ar_camera *cam, const ar_pose *T, double margin,
                             int rect[4]) {
  double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
  for (int i = 0; i < b->n_tags; i++) {
    double c[4][3];
    ar_board_tag_corners(b, i, c);
    for (int k = 0; k < 4; k++) {
      double p[3], px[2];
      ar_pose_apply(T, c[k], p);
      if (ar_camera_project(cam, p, px)) continue;
      for (int a = 0; a < 2; a++) lo[a] = fmin(lo[a], px[a]), hi[a] = fmax(hi[a], px[a]);
    }
  }
  if (!(lo[0] < hi[0] && lo[1] < hi[1])) return false;
  double gx = (hi[0] - lo[0]) * margin + 16, gy = (hi[1] - lo[1]) * margin + 16;
  int x0 = (int)fmax(0, floor(lo[0] - gx)), y0 = (int)fmax(0, floor(lo[1] - gy));
  int x1 = (int)fmin(cam->width, ceil(hi[0] + gx)), y1 = (int)fmin(cam->height, ceil(hi[1] + gy));
  if (x1 - x0 < 5 || y1 - y0 < 5) return false;
  rect[0] = x0, rect[1] = y0, rect[2] = x1 - x0, rect[3] = y1 - y0;
  return true;
}
