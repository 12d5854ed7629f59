/* Pinhole camera with OpenCV's radial-tangential distortion, rational form included:
 * r2 = x^2 + y^2, radial = (1 + k1 r2 + k2 r4 + k3 r6) / (1 + k4 r2 + k5 r4 + k6 r6),
 * xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2), yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
 * (OpenCV's calib3d documentation, "Detailed description"). */
#include "camera_models.h"

#include <math.h>

enum { K1, K2, P1, P2, K3, K4, K5, K6 };

/* Distorts normalised (x, y); Jd = d(xd, yd)/d(x, y) row-major when not NULL. */
static int distort(const double *k, double x, double y, double out[2], double Jd[4]) {
  double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  double num = 1 + k[K1] * r2 + k[K2] * r4 + k[K3] * r6;
  double den = 1 + k[K4] * r2 + k[K5] * r4 + k[K6] * r6;
  if (!(fabs(den) > 1e-12)) return AR_EDOMAIN;
  double radial = num / den;
  out[0] = x * radial + 2 * k[P1] * x * y + k[P2] * (r2 + 2 * x * x);
  out[1] = y * radial + k[P1] * (r2 + 2 * y * y) + 2 * k[P2] * x * y;
  if (Jd) {
    double dnum = k[K1] + 2 * k[K2] * r2 + 3 * k[K3] * r4;
    double dden = k[K4] + 2 * k[K5] * r2 + 3 * k[K6] * r4;
    double drad = (dnum * den - num * dden) / (den * den); /* d radial / d r2 */
    Jd[0] = radial + 2 * x * x * drad + 2 * k[P1] * y + 6 * k[P2] * x;
    Jd[1] = 2 * x * y * drad + 2 * k[P1] * x + 2 * k[P2] * y;
    Jd[2] = 2 * x * y * drad + 2 * k[P1] * x + 2 * k[P2] * y;
    Jd[3] = radial + 2 * y * y * drad + 6 * k[P1] * y + 2 * k[P2] * x;
  }
  return AR_OK;
}

int ar_pinhole_project(const ar_camera *cam, const double p[3], double px[2], double J[6]) {
  if (!(p[2] > 0)) return AR_EDOMAIN;
  double x = p[0] / p[2], y = p[1] / p[2], d[2], Jd[4];
  int rc = distort(cam->dist, x, y, d, J ? Jd : NULL);
  if (rc) return rc;
  px[0] = cam->fx * d[0] + cam->cx;
  px[1] = cam->fy * d[1] + cam->cy;
  if (J) {
    double iz = 1.0 / p[2];
    /* d(x, y)/d(X, Y, Z) = [[1/Z, 0, -x/Z], [0, 1/Z, -y/Z]] */
    for (int r = 0; r < 2; r++) {
      double f = r == 0 ? cam->fx : cam->fy;
      double a = Jd[2 * r], b = Jd[2 * r + 1];
      J[3 * r + 0] = f * a * iz;
      J[3 * r + 1] = f * b * iz;
      J[3 * r + 2] = -f * (a * x + b * y) * iz;
    }
  }
  return AR_OK;
}

/* Residual of distort(x, y) against the target, its Jacobian, and its squared norm. */
static double residual(const double *k, double x, double y, double tx, double ty, double e[2],
                       double Jd[4]) {
  double d[2];
  if (distort(k, x, y, d, Jd)) return INFINITY;
  e[0] = d[0] - tx, e[1] = d[1] - ty;
  return e[0] * e[0] + e[1] * e[1];
}

/* A solution is physical only where the distortion has not folded over: the radial factor
 * positive and the mapping orientation-preserving there. */
static bool unfolded(const double *k, double x, double y) {
  double d[2], Jd[4], r2 = x * x + y * y;
  double num = 1 + k[K1] * r2 + k[K2] * r2 * r2 + k[K3] * r2 * r2 * r2;
  double den = 1 + k[K4] * r2 + k[K5] * r2 * r2 + k[K6] * r2 * r2 * r2;
  return distort(k, x, y, d, Jd) == AR_OK && num / den > 0 && Jd[0] * Jd[3] - Jd[1] * Jd[2] > 0;
}

/* Gauss-Newton with backtracking on distort(x, y) = target, from the distorted point itself. */
int ar_pinhole_unproject(const ar_camera *cam, const double px[2], double ray[3]) {
  const double *k = cam->dist;
  double tx = (px[0] - cam->cx) / cam->fx, ty = (px[1] - cam->cy) / cam->fy;
  double x = tx, y = ty, tol = 1e-15 * (1 + fabs(tx) + fabs(ty)), e[2] = {0}, Jd[4] = {0};
  double cost = residual(k, x, y, tx, ty, e, Jd);
  for (int iter = 0; iter < 100 && isfinite(cost); iter++) {
    if (fabs(e[0]) <= tol && fabs(e[1]) <= tol) {
      if (!unfolded(k, x, y)) return AR_EDOMAIN;
      double n = sqrt(x * x + y * y + 1);
      ray[0] = x / n, ray[1] = y / n, ray[2] = 1 / n;
      return AR_OK;
    }
    double det = Jd[0] * Jd[3] - Jd[1] * Jd[2];
    if (!(fabs(det) > 1e-300)) return AR_ENOCONVERGE; /* distortion folds over here */
    double sx = (Jd[3] * e[0] - Jd[1] * e[1]) / det, sy = (-Jd[2] * e[0] + Jd[0] * e[1]) / det;
    double step = 1, e_new[2] = {0}, J_new[4] = {0}, c_new = INFINITY;
    for (int halving = 0; halving < 30; halving++, step /= 2) {
      c_new = residual(k, x - step * sx, y - step * sy, tx, ty, e_new, J_new);
      if (c_new < cost) break;
    }
    if (!(c_new < cost)) {
      /* No step reduces the error: at the limit of double precision, or stuck far from it. */
      if (sqrt(cost) > 1e-11 * (1 + fabs(tx) + fabs(ty))) return AR_ENOCONVERGE;
      tol = INFINITY;
      continue;
    }
    x -= step * sx, y -= step * sy, cost = c_new;
    e[0] = e_new[0], e[1] = e_new[1];
    for (int i = 0; i < 4; i++) Jd[i] = J_new[i];
  }
  return AR_ENOCONVERGE;
}
