/* Fisheye Kannala-Brandt as OpenCV's cv::fisheye: theta_d = theta (1 + k1 t^2 + k2 t^4 + k3 t^6
 * + k4 t^8), pixel = f * theta_d * (X, Y) / |(X, Y)| + c. OpenCV computes theta = atan(r) with
 * r = |(X, Y)| / Z, which only holds for Z > 0; we use theta = atan2(|(X, Y)|, Z), identical there
 * and valid beyond 180 degrees of field of view (up to max_theta). */
#include "camera_models.h"

#include <math.h>

#define DEFAULT_MAX_THETA (0.55 * M_PI)

static double max_theta(const ar_camera *cam) {
  return cam->max_theta > 0 ? cam->max_theta : DEFAULT_MAX_THETA;
}

/* theta_d(theta) and its derivative. */
static double theta_d(const double *k, double t, double *dt) {
  double t2 = t * t;
  double poly = 1 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3])));
  if (dt) *dt = 1 + t2 * (3 * k[0] + t2 * (5 * k[1] + t2 * (7 * k[2] + t2 * 9 * k[3])));
  return t * poly;
}

/* The model must be invertible: theta_d strictly increasing on [0, max_theta]. */
int ar_fisheye_validate(const ar_camera *cam) {
  double limit = max_theta(cam);
  if (!(limit > 0 && limit < M_PI)) {
    ar_log(AR_LOG_ERROR, "fisheye camera: max_theta %g must be in (0, pi)", limit);
    return AR_EINVAL;
  }
  for (int i = 0; i <= 1000; i++) {
    double d;
    theta_d(cam->dist, limit * i / 1000.0, &d);
    if (!(d > 0)) {
      ar_log(AR_LOG_ERROR, "fisheye camera: distortion k1..k4 fold over at theta = %.3f rad "
             "(below max_theta %.3f)", limit * i / 1000.0, limit);
      return AR_EDOMAIN;
    }
  }
  return AR_OK;
}

int ar_fisheye_project(const ar_camera *cam, const double p[3], double px[2], double J[6]) {
  double rho2 = p[0] * p[0] + p[1] * p[1], rho = sqrt(rho2);
  double n2 = rho2 + p[2] * p[2];
  if (!(n2 > 0)) return AR_EDOMAIN;
  double theta = atan2(rho, p[2]);
  if (theta > max_theta(cam)) return AR_EDOMAIN;
  double dtd, td = theta_d(cam->dist, theta, &dtd), xn, yn, Jn[6];
  if (rho > 1e-9 * sqrt(n2)) {
    xn = td * p[0] / rho;
    yn = td * p[1] / rho;
    if (J) {
      /* d theta / d(X, Y, Z) = (Z X / (rho n2), Z Y / (rho n2), -rho / n2) */
      double dth[3] = {p[2] * p[0] / (rho * n2), p[2] * p[1] / (rho * n2), -rho / n2};
      double ux = p[0] / rho, uy = p[1] / rho, r3 = rho2 * rho;
      double dux[3] = {1 / rho - p[0] * p[0] / r3, -p[0] * p[1] / r3, 0};
      double duy[3] = {-p[0] * p[1] / r3, 1 / rho - p[1] * p[1] / r3, 0};
      for (int c = 0; c < 3; c++) {
        Jn[c] = dtd * dth[c] * ux + td * dux[c];
        Jn[3 + c] = dtd * dth[c] * uy + td * duy[c];
      }
    }
  } else { /* on the axis: theta_d ~ theta ~ rho / Z */
    if (!(p[2] > 0)) return AR_EDOMAIN;
    xn = p[0] / p[2];
    yn = p[1] / p[2];
    if (J) {
      double iz = 1 / p[2];
      Jn[0] = iz, Jn[1] = 0, Jn[2] = -xn * iz;
      Jn[3] = 0, Jn[4] = iz, Jn[5] = -yn * iz;
    }
  }
  px[0] = cam->fx * xn + cam->cx;
  px[1] = cam->fy * yn + cam->cy;
  if (J)
    for (int c = 0; c < 3; c++) J[c] = cam->fx * Jn[c], J[3 + c] = cam->fy * Jn[3 + c];
  return AR_OK;
}

/* Newton on theta_d(theta) = |pixel offset| / f. */
int ar_fisheye_unproject(const ar_camera *cam, const double px[2], double ray[3]) {
  double xn = (px[0] - cam->cx) / cam->fx, yn = (px[1] - cam->cy) / cam->fy;
  double target = sqrt(xn * xn + yn * yn);
  if (target < 1e-15) {
    ray[2] = 1;
    return AR_OK;
  }
  double limit = max_theta(cam), theta = target < limit ? target : limit;
  for (int iter = 0; iter < 60; iter++) {
    double d, e = theta_d(cam->dist, theta, &d) - target;
    if (fabs(e) <= 1e-15 * (1 + target)) {
      if (theta > limit * (1 + 1e-12)) return AR_EDOMAIN;
      double s = sin(theta) / target;
      ray[0] = xn * s, ray[1] = yn * s, ray[2] = cos(theta);
      return AR_OK;
    }
    if (!(d > 0)) return AR_ENOCONVERGE;
    theta -= e / d;
    if (!isfinite(theta) || theta < 0) return AR_ENOCONVERGE;
    if (theta > 1.2 * limit) return AR_EDOMAIN; /* beyond the model's range: no valid ray */
  }
  return AR_ENOCONVERGE;
}
