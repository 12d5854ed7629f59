/* arcalib: calibration. So far the calibration files: OpenCV FileStorage YAML (through the OpenCV
 * bridge, so OpenCV reads them back unchanged), ROS camera_info YAML and Kalibr camchain YAML, and
 * conversion between them. Intrinsics, response and probe calibration come with the rest of the
 * calibration issue. */
#ifndef ARCALIB_H
#define ARCALIB_H

#include "arcore.h"
#include "artracking.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum ar_calib_format {
  AR_CALIB_OPENCV = 1, /* cv::FileStorage YAML: camera_matrix, distortion_coefficients, ... */
  AR_CALIB_ROS = 2,    /* ROS camera_info YAML (camera_calibration_parsers) */
  AR_CALIB_KALIBR = 3, /* Kalibr camchain YAML, camera cam0 */
} ar_calib_format;

/* The format of a file, from its content; 0 when it is none of them. */
ar_calib_format ar_calib_detect(const char *path);
/* Reads a camera from any of the three (errors name the file and key). */
int ar_calib_read(const char *path, ar_camera *cam, ar_calib_format *format);
/* Writes a camera in a format, atomically. Kalibr cannot hold k3 or the rational terms (radtan has
 * four coefficients): writing a camera that has them is AR_EDOMAIN, naming what would be lost. */
int ar_calib_write(const char *path, ar_calib_format format, const ar_camera *cam);
/* "opencv", "ros", "kalibr" -> the format; 0 for anything else. */
ar_calib_format ar_calib_format_named(const char *name);

/* >>intrinsics ------------------------------------------------------------------------------ */

typedef struct ar_intrinsics_desc {
  enum ar_camera_model model; /* PINHOLE or FISHEYE */
  bool rational;              /* PINHOLE: 8 distortion terms instead of 5 */
  double drop_factor;         /* a view whose RMS exceeds this x the median is dropped; 0: 3 */
  double drop_floor_px;       /* ... and exceeds this many pixels; 0: 0.5 */
} ar_intrinsics_desc;

#define AR_INTRINSICS_MAX_VIEWS 512

typedef struct ar_intrinsics_result {
  ar_camera camera;
  double rms;                              /* per-point RMS over the views kept, px */
  int views_used;
  double view_rms[AR_INTRINSICS_MAX_VIEWS]; /* per view (ours, through ar_camera_project); -1: dropped */
  double coverage;                          /* fraction of a 10x10 grid over the image with a point */
  double max_tilt_deg;                      /* largest angle between the target's normal and the axis */
} ar_intrinsics_result;

/* Appends one view from the board's tags detected in an image: four corners per tag of the board
 * (tags not on it ignored). AR_ERANGE (view not added) below min_tags tags; the caller names it. */
int ar_intrinsics_add_tags(ar_calib_views *views, const ar_board *board, const ar_detection *det, int n, int min_tags);

/* Calibrates width x height intrinsics from the views (OpenCV's solvers through the
 * bridge); views far worse than the median are named in the log, dropped and the solve repeated. */
int ar_intrinsics_calibrate(const ar_calib_views *views, int width, int height, const ar_intrinsics_desc *desc,
                            ar_intrinsics_result *out);

/* >>response curves ------------------------------------------------------------------------- */

typedef struct ar_response_desc {
  int samples;      /* pixels sampled (spread over the image, well exposed, flat); 0: 150 */
  double smoothness; /* lambda of the second-difference term; 0: 30 */
} ar_response_desc;

/* Debevec & Malik (1997): per channel, the inverse response g(z) = ln X(z) from a static bracket
 * of n >= 2 RGB8 images with exposure times, by least squares (SVD) with hat weights and a
 * smoothness term; X(128) = 1 per channel. Writes exposure[c][z] = exp(g(z)), the relative
 * exposure that gives pixel value z (the table ar_cv_merge_debevec and our fusion take). */
int ar_response_recover(const ar_image *const *images, const double *seconds, int n, const ar_response_desc *desc,
                        double (*exposure)[256]);

#ifdef __cplusplus
}
#endif
#endif
