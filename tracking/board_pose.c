/* The board's pose from all corners seen: OpenCV's IPPE (through the bridge) on corners undistorted
 * with the camera's own model, refined by Levenberg-Marquardt here, outlier tags dropped, a
 * covariance from the Jacobian. The corners' rays are turned first into a virtual pinhole camera
 * looking along their mean, so that a fisheye that sees the board near (or beyond) 90 degrees off
 * its axis still gets a well-posed PnP. The refinement is ours because OpenCV's solvePnPRefineLM
 * cost twice IPPE itself (0.18-0.22 ms against 0.095 for 30 tags, measured in the tracking loop),
 * which put pose and filter over 10 % of detection; this one costs a few microseconds. */
#include "tracking_internal.h"

#include <math.h>
#include <string.h>

#define MAX_POINTS (4 * 256)

typedef struct corner_set {
  int n;
  int tag_of[MAX_POINTS];        /* detection index of each point */
  double object[MAX_POINTS][3];  /* board frame */
  double pixel[MAX_POINTS][2];
  double normalised[MAX_POINTS][2]; /* in the virtual camera */
  double R_virtual[9];              /* camera -> virtual camera, whose z is the rays' mean */
} corner_set;

/* The corners of detections whose id is on the board and whose rays unproject, and the virtual
 * camera along their mean; corners more than 87 degrees off it are left out. */
static void gather(const ar_board *b, const ar_camera *cam, const ar_detection *det, int n,
                   const bool *dropped, corner_set *s, double (*rays)[3]) {
  s->n = 0;
  double mean[3] = {0, 0, 0};
  for (int i = 0; i < n && s->n + 4 <= MAX_POINTS; i++) {
    int t = ar_board_find(b, det[i].id);
    if (t < 0 || dropped[i]) continue;
    double obj[4][3];
    ar_board_tag_corners(b, t, obj);
    bool ok = true;
    for (int k = 0; k < 4 && ok; k++) ok = ar_camera_unproject(cam, det[i].corners[k], rays[s->n + k]) == AR_OK;
    if (!ok) continue;
    for (int k = 0; k < 4; k++) {
      double *r = rays[s->n], len = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
      for (int a = 0; a < 3; a++) r[a] /= len, mean[a] += r[a];
      memcpy(s->object[s->n], obj[k], sizeof obj[k]);
      memcpy(s->pixel[s->n], det[i].corners[k], sizeof s->pixel[0]);
      s->tag_of[s->n++] = i;
    }
  }
  double len = sqrt(mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]);
  if (!(len > 0)) {
    s->n = 0;
    return;
  }
  for (int a = 0; a < 3; a++) mean[a] /= len;
  tracking_rotation_to_axis(mean, s->R_virtual);
  int kept = 0;
  for (int i = 0; i < s->n; i++) {
    const double *R = s->R_virtual, *r = rays[i];
    double v[3] = {R[0] * r[0] + R[1] * r[1] + R[2] * r[2], R[3] * r[0] + R[4] * r[1] + R[5] * r[2],
                   R[6] * r[0] + R[7] * r[1] + R[8] * r[2]};
    if (v[2] <= 0.05) continue;
    memmove(s->object[kept], s->object[i], sizeof s->object[0]);
    memmove(s->pixel[kept], s->pixel[i], sizeof s->pixel[0]);
    s->tag_of[kept] = s->tag_of[i];
    s->normalised[kept][0] = v[0] / v[2], s->normalised[kept][1] = v[1] / v[2];
    kept++;
  }
  s->n = kept;
}

/* A pose of the virtual camera as the camera's: T_cam = R_virtual^T T_virtual; false when the
 * board is behind the virtual camera. */
static bool from_virtual(const corner_set *s, ar_pose *T) {
  if (!(T->t[2] > 0)) return false;
  ar_pose v = *T;
  const double *R = s->R_virtual;
  for (int r = 0; r < 3; r++) {
    for (int c = 0; c < 3; c++) T->R[3 * r + c] = R[r] * v.R[c] + R[3 + r] * v.R[3 + c] + R[6 + r] * v.R[6 + c];
    T->t[r] = R[r] * v.t[0] + R[3 + r] * v.t[1] + R[6 + r] * v.t[2];
  }
  return true;
}

/* Solves the 6 x 6 system A x = b by Gaussian elimination with partial pivoting; false if singular. */
static bool solve6(double A[36], double b[6], double x[6]) {
  for (int c = 0; c < 6; c++) {
    int p = c;
    for (int r = c + 1; r < 6; r++)
      if (fabs(A[6 * r + c]) > fabs(A[6 * p + c])) p = r;
    if (!(fabs(A[6 * p + c]) > 1e-300)) return false;
    for (int k = 0; k < 6; k++) {
      double t = A[6 * c + k];
      A[6 * c + k] = A[6 * p + k], A[6 * p + k] = t;
    }
    double t = b[c];
    b[c] = b[p], b[p] = t;
    for (int r = c + 1; r < 6; r++) {
      double f = A[6 * r + c] / A[6 * c + c];
      for (int k = c; k < 6; k++) A[6 * r + k] -= f * A[6 * c + k];
      b[r] -= f * b[c];
    }
  }
  for (int r = 5; r >= 0; r--) {
    double v = b[r];
    for (int k = r + 1; k < 6; k++) v -= A[6 * r + k] * x[k];
    x[r] = v / A[6 * r + r];
  }
  return true;
}

/* Sum of squared residuals of the normalised corners at pose T (of the virtual camera), and, when
 * JtJ is given, the Gauss-Newton system: residual derivatives by a small rotation on the left
 * (R' = exp(w) R: d p = w x (R X)) and the translation. Infinite when a point is behind. */
static double normalised_cost(const corner_set *s, const ar_pose *T, double JtJ[36], double Jte[6]) {
  double cost = 0;
  if (JtJ) memset(JtJ, 0, 36 * sizeof(double)), memset(Jte, 0, 6 * sizeof(double));
  for (int i = 0; i < s->n; i++) {
    double rp[3], p[3];
    ar_pose_rotate(T, s->object[i], rp);
    for (int k = 0; k < 3; k++) p[k] = rp[k] + T->t[k];
    if (!(p[2] > 1e-9)) return INFINITY;
    double iz = 1 / p[2], u = p[0] * iz, v = p[1] * iz;
    double e[2] = {u - s->normalised[i][0], v - s->normalised[i][1]};
    cost += e[0] * e[0] + e[1] * e[1];
    if (!JtJ) continue;
    /* d(u, v)/dp, then dp/dw = -[rp]x and dp/dt = I */
    double du[3] = {iz, 0, -u * iz}, dv[3] = {0, iz, -v * iz};
    double J[2][6];
    for (int r = 0; r < 2; r++) {
      const double *d = r ? dv : du;
      J[r][0] = d[1] * -rp[2] + d[2] * rp[1];
      J[r][1] = d[0] * rp[2] + d[2] * -rp[0];
      J[r][2] = d[0] * -rp[1] + d[1] * rp[0];
      for (int k = 0; k < 3; k++) J[r][3 + k] = d[k];
    }
    for (int a = 0; a < 6; a++) {
      Jte[a] += J[0][a] * e[0] + J[1][a] * e[1];
      for (int b = 0; b < 6; b++) JtJ[6 * a + b] += J[0][a] * J[0][b] + J[1][a] * J[1][b];
    }
  }
  return cost;
}

/* Levenberg-Marquardt from the starting pose, on the normalised corners: steps of
 * (JtJ + lambda diag JtJ) d = -Jte, lambda lowered after a step that reduces the cost and raised
 * after one that does not; stops when a step changes the cost by less than 1e-10 of it. */
static void refine_pose(const corner_set *s, ar_pose *T) {
  double JtJ[36], Jte[6], lambda = 1e-3;
  double cost = normalised_cost(s, T, JtJ, Jte);
  for (int it = 0; it < 30 && isfinite(cost); it++) {
    double A[36], b[6], d[6];
    memcpy(A, JtJ, sizeof A);
    for (int k = 0; k < 6; k++) A[7 * k] += lambda * JtJ[7 * k], b[k] = -Jte[k];
    if (!solve6(A, b, d)) return;
    ar_pose step, next;
    double t0[3] = {0, 0, 0};
    ar_pose_from_rvec(&step, d, t0);
    ar_pose_compose(&next, &step, T);
    for (int k = 0; k < 3; k++) next.t[k] = T->t[k] + d[3 + k];
    double c = normalised_cost(s, &next, NULL, NULL);
    if (c < cost) {
      bool done = cost - c < 1e-10 * cost;
      *T = next, cost = normalised_cost(s, T, JtJ, Jte), lambda = fmax(lambda / 10, 1e-12);
      if (done) return;
    } else {
      lambda *= 10;
      if (lambda > 1e8) return;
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

/* The reason for "no pose" when fewer than one tag's corners of the board are left. */
static int no_pose(ar_board_pose *out, int detections, int board_corners) {
  if (detections == 0) snprintf(out->no_pose, sizeof out->no_pose, "no tag detected");
  else if (board_corners == 0)
    snprintf(out->no_pose, sizeof out->no_pose, "none of the %d tags detected is on this board (family, ids?)", detections);
  else snprintf(out->no_pose, sizeof out->no_pose, "%d corners of the board left after the outliers: 4 are needed",
                board_corners);
  return AR_OK;
}

int ar_board_estimate_pose(const ar_board *b, const ar_camera *cam, const ar_detection *det, int n,
                           double outlier_px, ar_board_pose *out) {
  memset(out, 0, sizeof *out);
  if (!b || !cam || (!det && n) || n < 0 || ar_camera_validate(cam)) return AR_EINVAL;
  bool dropped[256] = {false};
  if (n > 256) n = 256;
  double limit_px = outlier_px > 0 ? outlier_px : 2.0;
  corner_set s; /* 85 KB on the stack: no allocation per frame */
  double rays[MAX_POINTS][3];
  for (;;) {
    gather(b, cam, det, n, dropped, &s, rays);
    if (s.n < 4) return no_pose(out, n, s.n); /* no pose */
    ar_pose sol[2];
    int count = 0;
    if (ar_cv_solve_pnp(&s.object[0][0], &s.normalised[0][0], s.n, true, sol, &count) || count < 1) {
      snprintf(out->no_pose, sizeof out->no_pose, "the PnP over %d corners found no solution", s.n);
      return AR_OK;
    }
    for (int k = 0; k < count; k++) refine_pose(&s, &sol[k]);
    if (count > 1 && !from_virtual(&s, &sol[1])) count = 1;
    if (!from_virtual(&s, &sol[0])) {
      if (count < 2) {
        snprintf(out->no_pose, sizeof out->no_pose, "the only solution puts the board behind the camera");
        return AR_OK;
      }
      sol[0] = sol[1], count = 1;
    }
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
    out->valid = ar_pose_is_valid(&sol[best], 1e-6) && isfinite(err[best]);
    if (out->valid) covariance(cam, &sol[best], &s, err[best], out->covariance);
    else snprintf(out->no_pose, sizeof out->no_pose, "the solution is not a finite rigid pose");
    return AR_OK;
  }
}

int ar_board_tags_in_view(const ar_board *b, const ar_camera *cam, const ar_pose *T, const ar_detection *det, int n,
                          int *unseen) {
  int in_view = 0, missed = 0;
  for (int i = 0; i < b->n_tags; i++) {
    double c[4][3];
    ar_board_tag_corners(b, i, c);
    bool inside = true;
    for (int k = 0; k < 4 && inside; k++) {
      double p[3], px[2];
      ar_pose_apply(T, c[k], p);
      inside = p[2] > 0 && !ar_camera_project(cam, p, px) && px[0] >= 2 && px[1] >= 2 && px[0] <= cam->width - 3 &&
               px[1] <= cam->height - 3;
    }
    if (!inside) continue;
    in_view++;
    bool found = false;
    for (int k = 0; k < n && !found; k++) found = det[k].id == b->tags[i].id;
    missed += !found;
  }
  if (unseen) *unseen = missed;
  return in_view;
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
