/* Camera models: validation and dispatch to the pinhole and fisheye files. */
#include "arcore.h"
#include "camera_models.h"

#include <math.h>

static bool finite_all(const double *v, int n) {
  for (int i = 0; i < n; i++)
    if (!isfinite(v[i])) return false;
  return true;
}

int ar_camera_validate(const ar_camera *cam) {
  if (!cam) return AR_EINVAL;
  if (cam->model != AR_CAMERA_PINHOLE && cam->model != AR_CAMERA_FISHEYE) {
    ar_log(AR_LOG_ERROR, "camera: unknown model %d", (int)cam->model);
    return AR_EINVAL;
  }
  if (cam->width <= 0 || cam->height <= 0) {
    ar_log(AR_LOG_ERROR, "camera: image size %dx%d is not positive", cam->width, cam->height);
    return AR_EINVAL;
  }
  if (!(isfinite(cam->fx) && cam->fx > 0) || !(isfinite(cam->fy) && cam->fy > 0)) {
    ar_log(AR_LOG_ERROR, "camera: focal length fx=%g fy=%g must be finite and > 0", cam->fx,
           cam->fy);
    return AR_EINVAL;
  }
  if (!isfinite(cam->cx) || !isfinite(cam->cy) || !finite_all(cam->dist, 8)) {
    ar_log(AR_LOG_ERROR, "camera: principal point or distortion is not finite");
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
