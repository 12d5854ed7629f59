/* Internal to core: the two camera models behind ar_camera_project/unproject. */
#ifndef AR_CAMERA_MODELS_H
#define AR_CAMERA_MODELS_H
#include "arcore.h"

int ar_pinhole_project(const ar_camera *cam, const double p[3], double px[2], double J[6]);
int ar_pinhole_unproject(const ar_camera *cam, const double px[2], double ray[3]);
int ar_fisheye_validate(const ar_camera *cam);
int ar_fisheye_project(const ar_camera *cam, const double p[3], double px[2], double J[6]);
int ar_fisheye_unproject(const ar_camera *cam, const double px[2], double ray[3]);
#endif
