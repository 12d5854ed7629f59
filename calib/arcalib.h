/* arcalib: calibration. Camera files (OpenCV FileStorage YAML through the OpenCV bridge, so OpenCV
 * reads them back unchanged; ROS camera_info and Kalibr camchain YAML) and conversion between them;
 * intrinsics from board views; response curves from brackets; the probe's pose on the board and
 * its radiometric scale against the scene camera. */
#ifndef ARCALIB_H
#define ARCALIB_H

#include "arcore.h"
#include "arcapture.h"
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
  const ar_camera *start;     /* FISHEYE: a first solve to start from (its intrinsics start OpenCV's
                                 solve, whose condition check is then left out); NULL: a blind start */
} ar_intrinsics_desc;

#define AR_INTRINSICS_MIN_VIEWS 4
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
 * (tags not on it ignored). Not added (the caller names the image): AR_ERANGE below min_tags tags;
 * AR_EEXIST when it repeats an earlier view (the same points within 1 px RMS: a still camera),
 * whose index goes to *earlier (else -1). */
int ar_intrinsics_add_tags(ar_calib_views *views, const ar_board *board, const ar_detection *det, int n, int min_tags,
                           int *earlier);
/* The same for a chessboard of cols x rows inner corners, square metres apart, found by
 * ar_cv_find_chessboard (corner i at ((i % cols) square, (i / cols) square, 0)). */
int ar_intrinsics_add_chessboard(ar_calib_views *views, int cols, int rows, double square, const double *corners,
                                 int *earlier);

/* Calibrates width x height intrinsics from AR_INTRINSICS_MIN_VIEWS or more views (OpenCV's
 * solvers through the bridge). Views whose points are collinear, views that make the fisheye
 * solve ill-conditioned and views far worse than the median are named in the log, dropped and the
 * solve repeated; AR_EINVAL (logged) when too few usable views remain. */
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

/* Robertson, Borman & Stevenson (2003) as an option: the curve and the radiance of every pixel
 * estimated in turn, from a linear start, with their Gaussian-like weights; stopped as OpenCV's
 * CalibrateRobertson is. Less accurate than Debevec-Malik on noisy brackets (docs/calibration.md). */
typedef struct ar_robertson_desc {
  int max_steps;    /* 0: 30 (OpenCV's default) */
  double threshold; /* stop when the curve's summed change |I_new - I| over the 256 values is under
                       it; 0: 0.01 */
  bool raw;         /* the curve as the steps leave it (need not increase: for comparison); else the
                       least-squares increasing fit of its log, weighted by each value's samples */
} ar_robertson_desc;

/* exposure[c][z] as ar_response_recover writes it (X(128) = 1); *steps (may be NULL): steps taken. */
int ar_response_recover_robertson(const ar_image *const *images, const double *seconds, int n,
                                  const ar_robertson_desc *desc, double (*exposure)[256], int *steps);

#define AR_SESSION_STILLS_MAX 20

/* A static scene's exposures in a session's stream: one image per exposure time, the mean of its
 * frames (noise averaged down), for ar_response_recover. */
typedef struct ar_session_stills {
  int n;
  ar_image images[AR_SESSION_STILLS_MAX]; /* RGB8, owned */
  double seconds[AR_SESSION_STILLS_MAX];
  int frames[AR_SESSION_STILLS_MAX];      /* frames averaged into each */
} ar_session_stills;

/* Gathers the frames of the stream whose exposure is known to be in effect (in a bracket the
 * recorder completed, or asked for settle_frames running; 0: 8) and that are not damaged, by
 * exposure. AR_ERANGE (logged) when more than AR_SESSION_STILLS_MAX exposures; the frames' sizes
 * must agree. Free with ar_session_stills_free. */
int ar_session_stills_read(const char *dir, const char *stream, int settle_frames, ar_session_stills *out);
void ar_session_stills_free(ar_session_stills *s);

/* >>the probe's pose and radiometric scale --------------------------------------------------- */

/* The probe file (OpenCV FileStorage YAML, like the camera files): R_board_probe (3x3),
 * t_board_probe (3x1, metres) and how well they were measured; radiometric_scale (1x3) when it
 * was: scene-camera radiance units per probe radiance unit, per channel (L_scene = scale x L_probe). */
typedef struct ar_probe_calib {
  ar_pose T_board_probe;
  int frames;              /* probe frames with a board pose */
  double rms_px;           /* mean reprojection RMS over those frames */
  double spread_deg;       /* RMS angle of the per-frame poses about the result */
  double spread_m;         /* RMS distance of the per-frame positions about it */
  bool has_scale;
  double scale[3];
  double scale_spread[3];  /* median absolute deviation of the samples, relative to the scale */
  int scale_samples;       /* white-paper samples seen well by both cameras */
} ar_probe_calib;

int ar_probe_calib_write(const char *path, const ar_probe_calib *calib);
/* Missing keys, matrices of the wrong size, values that are not finite, a rotation that is not one,
 * a scale that is not > 0 are refused with the file's and the key's name. */
int ar_probe_calib_read(const char *path, ar_probe_calib *calib);

#define AR_WHITE_POINTS_MAX 4096

/* Points of the board's white paper: midpoints between neighbouring tags (centres closer than
 * twice the larger size, diagonals included) that lie off every tag's black square by 10 % of its
 * size. Returns how many (at most max). */
int ar_board_white_points(const ar_board *board, double (*points)[3], int max);

/* Linear radiance of an RGB8 frame: response X(z) / seconds per channel, -1 where z is within 6
 * of 0 or 255 (not measured). rgbf is the caller's, same size. */
int ar_linearise(const ar_image *rgb8, const ar_response *response, double seconds, ar_image *rgbf);

/* The radiance at a board point seen by a camera at T_cam_board: the mean of the 3 x 3 pixels round
 * its projection, when all are measured and flat (max / min <= 1.2 per channel, so that a pixel
 * mixed with ink is left out). False when it is not seen so. */
bool ar_board_point_radiance(const ar_camera *cam, const ar_pose *T_cam_board, const ar_image *rgbf,
                             const double point[3], double rgb[3]);

typedef struct ar_probe_calib_desc {
  const char *session;
  const char *probe_stream, *scene_stream; /* NULL: "probe", "scene" */
  const ar_board *board;
  const ar_camera *probe_camera, *scene_camera;
  const ar_response *probe_response, *scene_response; /* both, or NULL: no radiometric scale */
  int min_tags;      /* board tags a probe frame needs for its pose; 0: 2 */
  int settle_frames; /* a frame's exposure counts as known once it has been asked for this many
                        frames running (above any camera's latency); 0: 8 */
  double max_pair_ms; /* scene and probe frames paired within this; 0: 50 */
  /* The fallback for a probe that cannot see the board: it stands level (z up from the board plane)
   * on a base printed with a tag (not on the board) whose x is the probe image's x, seen by the scene
   * camera; its yaw and position come from that tag, the lens lens_height above the tag's centre. */
  bool level;
  int tag_id;
  double tag_size, lens_height; /* metres */
} ar_probe_calib_desc;

/* With desc->level: the probe's pose from the scene frames that see both the board and its tag (yaw
 * by the circular mean, position by the mean; spread_deg the RMS yaw spread); frames counts them.
 * Otherwise, from a session in which a static probe sees the board (near its horizon): the probe's pose,
 * the weighted mean (by tags) of the inverse of each probe frame's board pose (fisheye model,
 * detection at full resolution); then, with both responses, the radiometric scale: the median over
 * white-paper points and paired frames of L_scene / L_probe, from frames whose exposure is known
 * (fixed for settle_frames; bracketed probe frames do not count) and not degraded. AR_ENOTFOUND
 * (logged) when no probe frame gives a pose. */
int ar_probe_calibrate_session(const ar_probe_calib_desc *desc, ar_probe_calib *out);

#ifdef __cplusplus
}
#endif
#endif
