/* Camera models: validation and dispatch to the pinhole and fisheye files. */
#include "arcore.h"
#include "camera_models.h"

#include <math.h>

static bool finite_all(const double *v, int n) {
  for (int i = 0; i < n; i++)
    if (!isfinite(v[i])) return false;
  return true;
}

int ar_camera_matrix_check(const double K[9], const char *path, const char *key) {
  double f = fabs(K[0]) > fabs(K[4]) ? fabs(K[0]) : fabs(K[4]);
  if (!(fabs(K[1]) <= 1e-6 * f)) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' has a skew of %g (K[0][1]); arlux's cameras have none: recalibrate without skew", path,
           key, K[1]);
    return AR_EFORMAT;
  }
  if (K[3] != 0 || K[6] != 0 || K[7] != 0 || K[8] != 1) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' is not a camera matrix: its rows must be [fx 0 cx], [0 fy cy], [0 0 1] (it has [%g %g %g] last)",
           path, key, K[6], K[7], K[8]);
    return AR_EFORMAT;
  }
  return AR_OK;
}

int ar_camera_validate(const ar_camera *cam) {
  if (!cam) return AR_EINVAL;
  if (!isfinite(cam->max_theta) || cam->max_theta < 0) {
    ar_log(AR_LOG_ERROR, "camera: max_theta %g is not a finite angle >= 0 (0: the model's default)", cam->max_theta);
    return AR_EINVAL;
  }
  if (cam->model != AR_CAMERA_PINHOLE && cam->model != AR_CAMERA_FISHEYE) {
    ar_log(AR_LOG_ERROR, "camera: unknown model %d", (int)cam->model);
    return AR_EINVAL;
  }
  if (cam->width <= 0 || cam->height <= 0 || cam->width > AR_CAMERA_MAX_SIDE || cam->height > AR_CAMERA_MAX_SIDE) {
    ar_log(AR_LOG_ERROR, "camera: image size %dx%d is not within 1..%d", cam->width, cam->height, AR_CAMERA_MAX_SIDE);
    return AR_EINVAL;
  }
  /* A focal length beyond 1000 image widths is a lens of under 0.06 degrees: a typo, not a camera. */
  double f_max = 1000.0 * (cam->width > cam->height ? cam->width : cam->height);
  if (!(isfinite(cam->fx) && cam->fx > 0 && cam->fx <= f_max) || !(isfinite(cam->fy) && cam->fy > 0 && cam->fy <= f_max)) {
    ar_log(AR_LOG_ERROR, "camera: focal length fx=%g fy=%g must be > 0 and at most %g (1000 image sides)", cam->fx,
           cam->fy, f_max);
    return AR_EINVAL;
  }
  if (!isfinite(cam->cx) || !isfinite(cam->cy) || !finite_all(cam->dist, 8) || fabs(cam->cx) > 10.0 * cam->width ||
      fabs(cam->cy) > 10.0 * cam->height) {
    ar_log(AR_LOG_ERROR, "camera: principal point (%g, %g) or distortion is not finite or lies far off the image",
           cam->cx, cam->cy);
    return AR_EINVAL;
  }
  if (cam->model == AR_CAMERA_FISHEYE) return ar_fisheye_validate(cam);
  return AR_OK;
}

int ar_camera_project(const ar_camera *cam, const double p_cam[3], double px[2]) {
  return ar_camera_project_jacobian(cam, p_cam, px, NULL);
}

int ar_camera_project_jacobian(const ar_camera *cam, const double p_cam[3], double px[2],
                               double J[6]) {
  px[0] = px[1] = 0;
  if (!finite_all(p_cam, 3)) return AR_EDOMAIN;
  if (cam->model == AR_CAMERA_FISHEYE) return ar_fisheye_project(cam, p_cam, px, J);
  return ar_pinhole_project(cam, p_cam, px, J);
}

int ar_camera_unproject(const ar_camera *cam, const double px[2], double ray[3]) {
  ray[0] = ray[1] = ray[2] = 0;
  if (!finite_all(px, 2)) return AR_EDOMAIN;
  if (cam->model == AR_CAMERA_FISHEYE) return ar_fisheye_unproject(cam, px, ray);
  return ar_pinhole_unproject(cam, px, ray);
}
