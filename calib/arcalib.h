/* arcalib: calibration. Camera files (OpenCV FileStorage YAML through the OpenCV bridge, so OpenCV
 * reads them back unchanged; ROS camera_info and Kalibr camchain YAML) and conversion between them;
 * intrinsics from board views; response curves from brackets; the probe's pose on the board and
 * its radiometric scale against the scene camera. */
#ifndef ARCALIB_H
#define ARCALIB_H

#include "arcore.h"
#include "arcapture.h"
#include "artracking.h"
#include "arrender.h"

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

/* >>the real table's material (the paper's section 5) ---------------------------------------- */

/* The Phong model the renderer draws (ar_material): radiance toward v of a surface point lit by L,
 *   L_o = rho_d / pi E + rho_s S_n(r),  S_n(r) = (n + 2) / (2 pi) int L(w) max(0, w.r)^n (w.N) dw,
 * r the mirror of v about the normal N, E the irradiance. The search space: rho_d per channel and
 * rho_s in 0..1 with rho_d + rho_s <= 1, n in AR_MATERIAL_N_MIN..AR_MATERIAL_N_MAX (searched on a
 * log scale). */
#define AR_MATERIAL_N_MIN 0.5
#define AR_MATERIAL_N_MAX 2000.0
#define AR_MATERIAL_PARAMS 5 /* rho_d r g b, rho_s, ln n */

/* One observation: a surface point seen by the camera. */
typedef struct ar_material_sample {
  double normal[3];   /* unit, away from the surface */
  double view[3];     /* unit, from the point toward the eye */
  double radiance[3]; /* linear, measured (the camera's inverse response over exposure) */
  int lighting;       /* which of the problem's lightings lights it */
} ar_material_sample;

/* Samples with their light: per sample the diffuse term E / pi and S_n on a grid of n, so that
 * a model's cost is a few operations per sample whatever n is. The lights count as discs of their
 * solid angle, the ambient SH as a grid over the hemisphere above each normal. */
typedef struct ar_material_problem ar_material_problem;

/* AR_EINVAL (logged) for no samples, a lighting index out of range, a normal or view that is not
 * unit or a view below the surface, radiance that is not finite and >= 0, lighting that fails
 * ar_render_lighting_validate. */
int ar_material_problem_create(ar_material_problem **out, const ar_material_sample *samples, int n,
                               const ar_render_lighting *lightings, int n_lightings);
void ar_material_problem_destroy(ar_material_problem *p);
int ar_material_problem_samples(const ar_material_problem *p);
/* Sample i as given. */
const ar_material_sample *ar_material_problem_sample(const ar_material_problem *p, int i);
/* The model's radiance of sample i for material m. */
void ar_material_predict(const ar_material_problem *p, int i, const ar_material *m, double rgb[3]);
/* The same without the tables: the integral summed direction by direction with pow (for tests and
 * benchmarks: the truth the tables are measured against). */
void ar_material_render_exact(const ar_render_lighting *lighting, const ar_material_sample *s, const ar_material *m,
                              double rgb[3]);
/* Parameter vectors (rho_d r g b, rho_s, ln n) and materials; the bounds of each parameter. */
void ar_material_from_params(const double x[AR_MATERIAL_PARAMS], ar_material *m);
void ar_material_to_params(const ar_material *m, double x[AR_MATERIAL_PARAMS]);
void ar_material_param_bounds(double lo[AR_MATERIAL_PARAMS], double hi[AR_MATERIAL_PARAMS]);
/* The paper's cost: sum over samples and channels of |model - measured|, divided by the summed
 * measured radiance (so that it does not depend on the light's units). Energy (rho_d + rho_s <= 1)
 * is kept by scaling rho_d down where it is exceeded. Counts an evaluation. */
double ar_material_cost(const ar_material_problem *p, const double x[AR_MATERIAL_PARAMS]);
/* Evaluations of ar_material_cost since the problem was made or the count reset. */
long ar_material_evaluations(ar_material_problem *p, bool reset);
/* Levenberg-Marquardt on the relative residuals from x (within the bounds, at most iterations
 * steps): the local refinement of the GA, and the peer's method. Returns the final L1 cost. */
double ar_material_refine_lm(const ar_material_problem *p, double x[AR_MATERIAL_PARAMS], int iterations);

typedef struct ar_material_fit_options {
  uint64_t seed;          /* same seed, same result */
  int population;         /* genomes (0: 100) */
  int max_evaluations;    /* budget of cost evaluations, local refinement included (0: 20000) */
  int tournament;         /* genomes drawn for each parent (0: 3) */
  int elite;              /* best genomes kept over a restart (0: 5) */
  int stall;              /* steps without a better best before a restart (0: 600) */
  int restarts;           /* restarts at most; the search ends at the next stall after them (0: 1) */
  bool no_refine;         /* the GA alone (no LM on the best genomes) */
  bool paper;             /* the paper's GA: n searched on a linear scale, roulette selection, fixed
                             mutation, no elitism on restart, no refinement, no restarts */
} ar_material_fit_options;

typedef struct ar_material_estimate {
  ar_material material;        /* the fit; with specular not identifiable, the diffuse-only fit */
  ar_material fit;             /* the full model's best fit, whatever its confidence */
  double diffuse_linear[3];    /* the linear step's albedo (with the virtual light) */
  double virtual_light[3];     /* the virtual light's share of the diffuse radiance (0: none fitted) */
  double cost;                 /* ar_material_cost of fit */
  double rms_relative;         /* RMS residual over the mean measured radiance */
  double rms_diffuse_only;     /* the same for the diffuse-only fit (rho_s = 0) */
  long evaluations;
  int steps, restarts, refinements;
  /* 95 % intervals from the Gauss-Newton Hessian of the residuals at the fit, scaled by the
   * residuals' variance. */
  double ci_diffuse[3][2], ci_specular[2], ci_exponent[2];
  bool specular_identifiable;  /* rho_s's and n's intervals are narrow and the lobe explains much of what
                                  the diffuse-only fit leaves: the samples hold a highlight */
  char reason[200];            /* why it is or is not */
  double ms;
} ar_material_estimate;

/* The diffuse albedo per channel by linear least squares with one virtual light (Gibson et al.
 * 2001: radiance = rho_d E / pi + b, b the light the capture missed, fitted where E varies enough
 * over the samples to tell it from rho_d, else 0), iterated with the samples most like a highlight
 * left out. */
int ar_material_fit_diffuse(const ar_material_problem *p, double rho_d[3], double virtual_light[3]);
/* The full model by the steady-state GA (seeded by the linear step), LM-refined, with its
 * intervals and identifiability. AR_EINVAL for no samples. */
int ar_material_fit(ar_material_problem *p, const ar_material_fit_options *opt, ar_material_estimate *out);

/* Per lighting (a frame's): the median over its samples of measured over modelled luma under m. A
 * lighting whose median is off by more than tolerance (relative) does not describe its frame (a
 * light switched on or off after the probe's bracket): keep[k] false. Returns how many are dropped
 * (or AR_ENOMEM). */
int ar_material_check_lightings(const ar_material_problem *p, const ar_material *m, int n_lightings, double tolerance,
                                bool *keep);

/* The paper's experiment (section 5.2) made concrete: a Phong material under a room's light (an
 * ambient sky of order 4, a window and a lamp as discs), count samples of a table (normal +z) seen
 * from directions spread over the hemisphere, half of them near the lights' mirror directions;
 * radiance summed exactly (ar_material_render_exact), with Gaussian noise of `noise` times the
 * radiance (0: none). The material is drawn from seed when random is true (rho_d 0.05..0.7 per
 * channel, rho_s 0.02..0.3, n 1..200 log-uniform), else *material is used. samples: count, malloc'ed. */
int ar_material_experiment(uint64_t seed, int count, double noise, bool random, ar_material *material,
                           ar_render_lighting *lighting, ar_material_sample **samples);

/* Observations of the table plane (z = 0, normal +z) in one scene frame. */
typedef struct ar_table_view {
  const ar_camera *camera;
  const ar_pose *T_cam_board;
  const ar_image *frame;           /* RGB8 as the camera gave it */
  const ar_response *response;     /* the camera's inverse response */
  double seconds[3];               /* the frame's exposure per channel (the index's in each, or the paper's
                                      with its white balance) */
  const ar_render_lighting *lighting; /* board frame, the camera's radiance units */
  const ar_scene_desc *scene;      /* the table's extent, phantoms, virtual objects */
  const double (*excluded)[4];     /* board-frame rectangles x0 y0 x1 y1 left out (the printed board, the
                                      objects' footprints) */
  int n_excluded;
  int stride;                      /* pixels between samples (0: 8) */
} ar_table_view;

typedef struct ar_table_counts {
  long seen;        /* grid pixels on the table */
  long clipped;     /* a channel within 6 codes of 0 or 255 */
  long shadowed;    /* a phantom stands between the point and a light that casts shadows */
  long excluded;    /* on the board, under an object, on or near a phantom */
  long kept;
} ar_table_counts;

/* Appends the frame's usable table pixels to samples (grown with realloc; lighting index given),
 * counting what was left out and why. */
int ar_table_observe(const ar_table_view *v, int lighting, ar_material_sample **samples, int *n, int *cap,
                     ar_table_counts *counts);

/* The estimate as YAML (docs/calibration.md): the material (read back by a scene file's
 * table.material_file), the intervals, identifiability and the samples' counts. */
int ar_material_write(const char *path, const ar_material_estimate *e, const ar_table_counts *counts, int frames);

#ifdef __cplusplus
}
#endif
#endif
