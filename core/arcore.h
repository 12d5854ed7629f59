/* arcore: the types every stage of arlux shares.
 *
 * Images, frame metadata, camera models (pinhole with OpenCV's radial-tangential and rational
 * distortion, fisheye Kannala-Brandt as cv::fisheye), rigid poses, error codes, logging, the
 * monotonic clock, per-stage timing, a deterministic random generator, and the OpenCV bridge.
 *
 * Conventions (docs/conventions in DESIGN.md): functions return 0 or a negative AR_E* code;
 * out-parameters are cleared first; nothing here calls exit() or abort().
 */
#ifndef ARCORE_H
#define ARCORE_H

#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* >>errors ---------------------------------------------------------------------------------- */

/* One list: name, value, message. AR_OK is 0; every error is negative. */
#define AR_ERROR_MAP(X)                                                        \
  X(OK, 0, "success")                                                          \
  X(EINVAL, -1, "invalid argument")                                            \
  X(ENOMEM, -2, "out of memory")                                               \
  X(EIO, -3, "input/output error")                                             \
  X(ENOENT, -4, "no such file or directory")                                   \
  X(EFORMAT, -5, "malformed input")                                            \
  X(EVERSION, -6, "unsupported format version")                                \
  X(ECRC, -7, "checksum mismatch")                                             \
  X(ENOSPC, -8, "storage full")                                                \
  X(ENOCONVERGE, -9, "iteration did not converge")                             \
  X(EDOMAIN, -10, "outside the model's valid domain")                          \
  X(EOF, -11, "end of stream")                                                 \
  X(EDECODE, -12, "frame could not be decoded")                                \
  X(EOPENCV, -13, "OpenCV reported an error")                                  \
  X(EEXIST, -14, "already exists")                                             \
  X(ESTATE, -15, "call not valid in this state")                               \
  X(ERANGE, -16, "value out of range")                                        \
  X(ETIMEDOUT, -17, "no frame in time")                                        \
  X(ENODEV, -18, "device lost")                                                \
  X(EBUSY, -19, "device busy or out of USB bandwidth")                         \
  X(ENOTFOUND, -20, "target not found")

enum ar_error {
#define AR_ERROR_ENUM(name, value, msg) AR_##name = (value),
  AR_ERROR_MAP(AR_ERROR_ENUM)
#undef AR_ERROR_ENUM
};

/* The message for an AR_* code; a static string, never NULL. */
const char *ar_strerror(int code);
/* The AR_* name of a code ("AR_ECRC"); a static string, never NULL. */
const char *ar_errname(int code);
/* Maps an errno value to the nearest AR_* code (ENOSPC, EFBIG, EDQUOT -> AR_ENOSPC). */
int ar_error_from_errno(int err);

/* >>input files ----------------------------------------------------------------------------- */

/* Limits on what a reader accepts before it parses a byte (FAULTS.md, "Command line"). */
#define AR_INPUT_TEXT_MAX_BYTES (64u << 20) /* a text file: index, events, YAML, JSON, CSV */
#define AR_INPUT_TABLE_MAX_BYTES (1u << 30) /* a session's index or events.csv */
#define AR_INPUT_MAX_NESTING 64             /* YAML/JSON: nested sequences and mappings */

/* Opens path for reading without ever blocking (O_NONBLOCK: a FIFO does not hang) and only when it
 * is a regular file of at most max_bytes (0: no limit): /dev/zero, a FIFO, a directory or an
 * oversized file is refused with a message naming the path (a missing or unreadable one returns
 * its errno's code without a message: the caller says what it needed it for). *f: caller closes
 * with fclose. */
int ar_input_open(const char *path, size_t max_bytes, FILE **f);
/* The first key that a block-style YAML mapping gives twice (same indentation, same parent), as
 * OpenCV's FileStorage and libyaml take the first or the last without a word: its 1-based line
 * and name (0: none). Flow-style mappings inside a line are not looked into. */
int ar_yaml_repeated_key(const char *text, size_t size, char *key, size_t key_size);
/* Before a library opens path itself (OpenEXR, assimp): AR_OK when it is a readable regular file,
 * else the reason said with the path ("no such file", "not a regular file", the errno's text). */
int ar_input_require(const char *path);
/* The whole regular file at path (at most max_bytes; 0: no limit) with a 0 byte after it; caller
 * frees *bytes. The same refusals as ar_input_open. */
int ar_input_read(const char *path, size_t max_bytes, uint8_t **bytes, size_t *size);
/* How deeply text (YAML, flow or block style, or JSON) nests sequences and mappings: the flow
 * brackets open at a point plus the block indentation levels above it, quotes and comments
 * skipped. A cheap scan done before a recursive parser (OpenCV's FileStorage) sees the text. */
int ar_text_nesting_depth(const char *text, size_t size);
/* ar_input_read + the nesting bound: refuses a text file nested deeper than AR_INPUT_MAX_NESTING
 * with a message naming the path. */
int ar_input_read_text(const char *path, uint8_t **bytes, size_t *size);

/* >>logging --------------------------------------------------------------------------------- */

enum ar_log_level { AR_LOG_SILENT = -1, AR_LOG_ERROR = 0, AR_LOG_WARN = 1, AR_LOG_INFO = 2, AR_LOG_DEBUG = 3 };

/* A hook receives every message at or below the current level; tests install one to capture. */
typedef void (*ar_log_hook)(enum ar_log_level level, const char *message, void *user);

/* Sets the most verbose level that is emitted (default AR_LOG_WARN). Not thread-safe. */
void ar_log_set_level(enum ar_log_level level);
enum ar_log_level ar_log_get_level(void);
/* Installs a hook (NULL restores the default, which writes "arlux: level: msg" to stderr). */
void ar_log_set_hook(ar_log_hook hook, void *user);
void ar_log(enum ar_log_level level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void ar_logv(enum ar_log_level level, const char *fmt, va_list ap);

/* >>clock and timing ------------------------------------------------------------------------ */

/* CLOCK_MONOTONIC in nanoseconds. */
int64_t ar_now_ns(void);
/* Every non-integer number of a cJSON tree (node and its siblings, recursively) to 10 significant
 * digits: values from floats (or sums of them) do not print with 17 digits of noise; integers
 * (counts, nanosecond times) stay exact. */
struct cJSON;
void ar_json_round_numbers(struct cJSON *node);

/* Per-stage timing: each stage keeps its last samples in a fixed ring (no allocation per frame). */
#define AR_TIMING_MAX_STAGES 32
#define AR_TIMING_RING 1024

typedef struct ar_timing ar_timing;
typedef struct ar_stage_stats {
  const char *name;   /* borrowed from the timing object, valid until ar_timing_destroy */
  uint64_t count;     /* samples recorded in total */
  double mean_ms;     /* over every sample recorded */
  double p50_ms;      /* over the last AR_TIMING_RING samples */
  double p95_ms;      /* over the last AR_TIMING_RING samples */
  double max_ms;      /* over every sample recorded */
} ar_stage_stats;

/* Caller frees with ar_timing_destroy. */
int ar_timing_create(ar_timing **out);
void ar_timing_destroy(ar_timing *t);
/* Adds one sample of duration_ns to the named stage (created on first use, name copied). */
int ar_timing_add(ar_timing *t, const char *stage, int64_t duration_ns);
/* Number of stages and the statistics of stage i (in order of first use). */
int ar_timing_stage_count(const ar_timing *t);
int ar_timing_stats(const ar_timing *t, int i, ar_stage_stats *out);

/* >>random ---------------------------------------------------------------------------------- */

/* xoshiro256** seeded through splitmix64: the same seed gives the same numbers everywhere. */
typedef struct ar_rng {
  uint64_t s[4];
} ar_rng;

void ar_rng_seed(ar_rng *rng, uint64_t seed);
uint64_t ar_rng_next(ar_rng *rng);
/* Uniform in [0, 1). */
double ar_rng_uniform(ar_rng *rng);
/* Standard normal (Box-Muller, no cached state). */
double ar_rng_normal(ar_rng *rng);
/* Poisson-distributed count with the given mean (exact for small means, normal beyond 64). */
double ar_rng_poisson(ar_rng *rng, double mean);

/* >>hashing --------------------------------------------------------------------------------- */

#define AR_FNV1A_BASIS 14695981039346656037ull
/* FNV-1a over n bytes, continuing from h (AR_FNV1A_BASIS to start). */
uint64_t ar_fnv1a(uint64_t h, const void *data, size_t n);

/* >>images ---------------------------------------------------------------------------------- */

enum ar_pixel_format {
  AR_PIX_GRAY8 = 1, /* 1 byte per pixel */
  AR_PIX_RGB8 = 2,  /* 3 bytes per pixel, R G B */
  AR_PIX_RGBF = 3,  /* 3 floats per pixel, linear */
  AR_PIX_RGBAF = 4, /* 4 floats per pixel, linear */
};

typedef struct ar_image {
  enum ar_pixel_format format;
  int width;     /* pixels */
  int height;    /* pixels */
  size_t stride; /* bytes from one row to the next, >= width * bytes per pixel */
  void *data;    /* first byte of row 0 */
  bool owned;    /* true when ar_image_free must release data */
} ar_image;

/* Bytes one pixel of the format takes (0 for an unknown format). */
size_t ar_pixel_size(enum ar_pixel_format format);
/* Allocates a zeroed image with a tight stride. Caller frees with ar_image_free. */
int ar_image_alloc(ar_image *img, enum ar_pixel_format format, int width, int height);
/* Wraps caller memory: borrowed, the memory must outlive the view. */
int ar_image_wrap(ar_image *img, enum ar_pixel_format format, int width, int height, size_t stride,
                  void *data);
/* A borrowed view of a rectangle of src (valid while src is). */
int ar_image_crop(ar_image *view, const ar_image *src, int x, int y, int width, int height);
/* Frees owned data and clears the struct; a no-op on borrowed views and cleared images. */
void ar_image_free(ar_image *img);
/* RGBF radiance to sRGB-encoded RGB8 for a person to look at: scaled so that the median luminance
 * (of the finite, positive pixels) becomes 0.18 times `key` (0: 1), then x / (1 + x) (Reinhard) and
 * the sRGB curve. Pixels that are not finite or negative come out black. out is allocated. */
int ar_image_tonemap(const ar_image *rgbf, double key, ar_image *out);
/* Address of pixel (x, y); no bounds check. */
static inline void *ar_image_at(const ar_image *img, int x, int y) {
  return (uint8_t *)img->data + (size_t)y * img->stride + (size_t)x * ar_pixel_size(img->format);
}

/* >>frame metadata -------------------------------------------------------------------------- */

enum ar_frame_flag {
  AR_FRAME_DEGRADED = 1u << 0,      /* decoded with warnings: shown, never fused or calibrated */
  AR_FRAME_DROPPED_BEFORE = 1u << 1, /* a sequence gap precedes this frame */
  AR_FRAME_SETTLING = 1u << 2,      /* exposure change not known to have taken effect */
  AR_FRAME_TIME_SUSPECT = 1u << 3,  /* the driver's timestamp went backwards, repeated or jumped > 1 s */
};

#define AR_STREAM_NAME_MAX 32

typedef struct ar_frame_meta {
  char stream[AR_STREAM_NAME_MAX]; /* stream name, e.g. "scene" or "probe" */
  uint64_t sequence;               /* driver sequence number */
  int64_t t_ns;                    /* our CLOCK_MONOTONIC time at dequeue */
  int64_t driver_t_ns;             /* the driver's timestamp */
  int64_t exposure_req_us;         /* exposure asked for, microseconds (0: not manual) */
  int64_t exposure_us;             /* exposure read back from the device, microseconds */
  double gain;                     /* analogue gain as read back (device units) */
  int64_t bracket_id;              /* bracket this frame belongs to, -1 for none */
  int bracket_index;               /* position in the bracket, -1 for none */
  uint32_t flags;                  /* ar_frame_flag bits */
} ar_frame_meta;

/* Clears a metadata record (bracket fields to -1). */
void ar_frame_meta_init(ar_frame_meta *m);
/* Writes flags as names joined by '|' ("" for none) into buf. Returns AR_ERANGE if too small. */
int ar_frame_flags_format(uint32_t flags, char *buf, size_t size);
/* Parses the format above; an unknown name is AR_EFORMAT. */
int ar_frame_flags_parse(const char *text, uint32_t *flags);

/* >>camera models --------------------------------------------------------------------------- */

enum ar_camera_model {
  AR_CAMERA_PINHOLE = 1, /* OpenCV radial-tangential: k1 k2 p1 p2 k3, optionally k4 k5 k6 */
  AR_CAMERA_FISHEYE = 2, /* Kannala-Brandt as cv::fisheye: k1 k2 k3 k4 on theta */
};

typedef struct ar_camera {
  enum ar_camera_model model;
  int width, height;   /* image size, pixels */
  double fx, fy;       /* focal lengths, pixels */
  double cx, cy;       /* principal point, pixels (OpenCV convention: centre of pixel 0 is 0) */
  /* PINHOLE: k1 k2 p1 p2 k3 k4 k5 k6 (OpenCV's order; rational when any of k4..k6 is non-zero).
   * FISHEYE: k1 k2 k3 k4. */
  double dist[8];
  double max_theta;    /* FISHEYE: largest angle from the axis the image covers (radians), 0: pi*0.55 */
} ar_camera;

#define AR_CAMERA_MAX_SIDE 65535 /* px, the largest image side a camera file may give */
/* Checks a camera: finite values, size within 1..AR_CAMERA_MAX_SIDE, 0 < fx, fy <= 1000 image sides,
 * the principal point within 10 image sides. Names the bad field in the log. */
int ar_camera_validate(const ar_camera *cam);
/* A calibration file's 3x3 camera matrix K (row-major): no skew, [0 fy cy] and [0 0 1] as its other rows;
 * AR_EFORMAT, logged with the file and the key, else. */
int ar_camera_matrix_check(const double K[9], const char *path, const char *key);
/* Projects a point in camera coordinates (metres, z forward) to pixels.
 * PINHOLE needs z > 0; FISHEYE any direction within max_theta of +z (beyond 180 degrees too).
 * Returns AR_EDOMAIN outside the domain. */
int ar_camera_project(const ar_camera *cam, const double p_cam[3], double px[2]);
/* As ar_camera_project, also with d(px)/d(p_cam) as a row-major 2x3 matrix. */
int ar_camera_project_jacobian(const ar_camera *cam, const double p_cam[3], double px[2],
                               double J[6]);
/* The unit ray through a pixel. Returns AR_ENOCONVERGE when the iteration did not converge
 * (then ray is zero) and AR_EDOMAIN when the pixel maps beyond the model's valid range. */
int ar_camera_unproject(const ar_camera *cam, const double px[2], double ray[3]);

/* >>poses ----------------------------------------------------------------------------------- */

/* A rigid transform T_a_b: p_a = R * p_b + t. R row-major with det(R) = +1, t in metres.
 * Double precision for tracking; ar_pose_to_mat4 gives cglm's column-major float matrix. */
typedef struct ar_pose {
  double R[9];
  double t[3];
} ar_pose;

void ar_pose_identity(ar_pose *T);
/* From a rotation vector (axis * angle, radians) and a translation. */
void ar_pose_from_rvec(ar_pose *T, const double rvec[3], const double t[3]);
/* The rotation vector of T's rotation. */
void ar_pose_to_rvec(const ar_pose *T, double rvec[3]);
/* out = a * b (T_a_c = T_a_b * T_b_c); out may alias a or b. */
void ar_pose_compose(ar_pose *out, const ar_pose *a, const ar_pose *b);
/* out = T^-1; out may alias T. */
void ar_pose_inverse(ar_pose *out, const ar_pose *T);
void ar_pose_apply(const ar_pose *T, const double p[3], double out[3]);
/* Rotation part only (for directions). */
void ar_pose_rotate(const ar_pose *T, const double v[3], double out[3]);
/* A pose whose camera at eye looks at target with up hinting the image's -y: T_cam_world. */
int ar_pose_look_at(ar_pose *T_cam_world, const double eye[3], const double target[3],
                    const double up[3]);
/* Finite, det(R) = +1 within tol and R^T R = I within tol. */
bool ar_pose_is_valid(const ar_pose *T, double tol);
/* The weighted mean of n >= 1 poses (weights > 0, NULL: equal): translations averaged, rotations
 * by the mean rotation vector about the running mean (two passes; exact for a common rotation,
 * second order in the spread otherwise). spread_rad and spread_m (may be NULL): the weighted RMS
 * angle and distance of the poses about the mean. */
int ar_pose_mean(const ar_pose *poses, const double *weights, int n, ar_pose *mean, double *spread_rad,
                 double *spread_m);
/* Angle of the relative rotation (radians) and distance between translations (metres). */
double ar_pose_rotation_angle(const ar_pose *a, const ar_pose *b);
double ar_pose_translation_distance(const ar_pose *a, const ar_pose *b);
/* cglm's mat4 (column-major float[4][4]) of T. */
void ar_pose_to_mat4(const ar_pose *T, float m[4][4]);

/* A file of poses per frame, CSV rows of timestamp (ns), sequence, r00..r22, tx, ty, tz (the
 * synthetic truth's scene_poses.csv; '#' lines skipped), sorted by sequence. A row that is not 14
 * numbers is refused with the file and line; the poses themselves are not checked here (a NaN row
 * is a frame without a usable pose). */
typedef struct ar_pose_row {
  uint64_t sequence;
  double t_ns;
  ar_pose T;
} ar_pose_row;
typedef struct ar_pose_file {
  int n;
  ar_pose_row *rows;
} ar_pose_file;
int ar_pose_file_read(const char *path, ar_pose_file *out); /* caller frees with ar_pose_file_free */
void ar_pose_file_free(ar_pose_file *f);
/* The pose of the frame with this sequence number, or NULL. */
const ar_pose *ar_pose_file_find(const ar_pose_file *f, uint64_t sequence);

/* >>OpenCV bridge (core/cv_bridge.cpp, the one C++ file; every exception becomes AR_EOPENCV) -- */

/* cv::projectPoints of n points (row-major n x 3) with rvec = 0, tvec = 0 and cam's distortion. */
int ar_cv_project_points(const ar_camera *cam, const double *points, int n, double *pixels);

/* Camera file in OpenCV FileStorage YAML (camera_matrix, distortion_coefficients, image_width,
 * image_height, distortion_model, avg_reprojection_error). rms < 0 omits the error key. */
int ar_cv_write_camera(const char *path, const ar_camera *cam, double rms);
int ar_cv_read_camera(const char *path, ar_camera *cam);

/* A named matrix of doubles (row-major) in an OpenCV FileStorage YAML file; 1 x 1 is a plain real.
 * optional: on reading, a missing key leaves data as it is and sets found = false. */
typedef struct ar_cv_named_matrix {
  const char *key;
  int rows, cols;
  double *data;
  bool optional;
  bool found; /* set by ar_cv_read_matrices */
} ar_cv_named_matrix;

/* Writes the matrices (and a "producer" string, may be NULL) atomically through cv::FileStorage. */
int ar_cv_write_matrices(const char *path, const ar_cv_named_matrix *m, int n, const char *producer);
/* Reads them: a missing required key, a matrix of another size or a value that is not finite is
 * AR_EFORMAT, logged with the file's and the key's name. */
int ar_cv_read_matrices(const char *path, ar_cv_named_matrix *m, int n);

/* cv::solvePnPGeneric on normalised image points (x/z, y/z; K = I, no distortion: callers undistort
 * with their own model) of n >= 4 coplanar-or-not object points (n x 3): IPPE for planar targets,
 * SQPnP otherwise; the starting poses, not refined (tracking refines them itself). Four points (one
 * tag) keep both IPPE solutions, sorted by error; more keep the best. *count: 1 or 2. */
int ar_cv_solve_pnp(const double *object, const double *normalised, int n, bool planar,
                    ar_pose solutions[2], int *count);

/* cv::MergeDebevec on n RGB8 images with exposure times (s) and an inverse response response[c][z]
 * (exposure per value and channel), into out (RGBF, caller's). threads: cv::setNumThreads (1: one
 * core). For comparison in benchmarks and tests. */
int ar_cv_merge_debevec(const ar_image *const *images, const double *seconds, int n, const double (*response)[256],
                        int threads, ar_image *out);

/* Least squares min |A x - b| by SVD (cv::solve, DECOMP_SVD): A is m x n row-major, x n values. */
int ar_cv_least_squares(const double *A, const double *b, int m, int n, double *x);
/* cv::CalibrateDebevec on n RGB8 images with exposure times: response[c][z] (relative exposure,
 * X(128) = 1 per channel, as ours) for comparison. samples: its sample count (0: 70). */
int ar_cv_calibrate_debevec(const ar_image *const *images, const double *seconds, int n, int samples,
                            double (*response)[256]);
/* cv::CalibrateRobertson (max_iter, threshold; 0: its 30 and 0.01), likewise X(128) = 1. */
int ar_cv_calibrate_robertson(const ar_image *const *images, const double *seconds, int n, int max_iter,
                              double threshold, double (*response)[256]);

/* Correspondences of a calibration target in several views: view v has counts[v] points, its
 * object points (x y z, metres, target frame) and image points (x y, pixels) following those of
 * the views before it. */
typedef struct ar_calib_views {
  int views;
  int *counts;
  double *object; /* 3 per point */
  double *image;  /* 2 per point */
} ar_calib_views;
void ar_calib_views_free(ar_calib_views *v);

/* Reads "image_0", "image_1", ... sequences of numbers (x y pairs, or x y z triples with dims 3)
 * from an OpenCV FileStorage file, as OpenCV's calibration test data stores them, into a new
 * buffer *values (caller frees) with counts[v] points per view (a new array, caller frees). */
int ar_cv_read_point_views(const char *path, int dims, double **values, int **counts, int *views);

/* cv::calibrateCamera (cam->model PINHOLE: 5 terms, or 8 with rational) or cv::fisheye::calibrate
 * (FISHEYE, RECOMPUTE_EXTRINSIC | CHECK_COND | FIX_SKEW, 20 iterations or 1e-6) on the views.
 * cam->model, width, height and (PINHOLE) rational choose the solve; the rest is written. rms:
 * the per-point RMS reprojection error (px). poses (views of them, may be NULL): T_camera_target.
 * When the fisheye solve's condition check fails for a view, AR_EDOMAIN with that view's index in
 * *ill_conditioned_view (else -1), so that the caller can drop it and solve again; when its
 * initial extrinsics fail for a view it does not name (a degenerate homography: corners beyond the
 * initial guess's field), AR_EDOMAIN with AR_CV_SOME_VIEW. */
#define AR_CV_SOME_VIEW (-2)
int ar_cv_calibrate_camera(const ar_calib_views *views, bool rational, ar_camera *cam, double *rms,
                           ar_pose *poses, int *ill_conditioned_view);
/* The fisheye solve from a first solve's intrinsics (USE_INTRINSIC_GUESS: its K and D start it),
 * without the condition check (the views the check refuses from a blind start are the ones far
 * off the axis that pin the principal point). */
int ar_cv_calibrate_fisheye_from(const ar_calib_views *views, const ar_camera *guess, ar_camera *cam, double *rms,
                                 ar_pose *poses);

/* A chessboard of cols x rows inner corners in an 8-bit grey image: cv::findChessboardCorners
 * (adaptive threshold, normalised image) refined by cv::cornerSubPix (a window of up to 11 x 11 px,
 * smaller where the squares are small). corners: 2 x cols x rows, row by row as OpenCV orders them.
 * *found false (AR_OK) when the board is not there whole. */
int ar_cv_find_chessboard(const ar_image *gray, int cols, int rows, double *corners, bool *found);
/* cv::cornerSubPix on n points (x y pairs, OpenCV's pixel convention, refined in place) with a
 * window of 2 half_window + 1 pixels: the point where the image's gradients around it all point
 * across the lines from it (a corner or a saddle of edges). */
int ar_cv_refine_corners(const ar_image *gray, double *points, int n, int half_window);

/* A marker found by OpenCV's ArUco detector: its id and corners (OpenCV's pixel convention, ArUco's
 * order: clockwise from the marker's top left). */
typedef struct ar_cv_marker {
  int id;
  double corners[4][2];
} ar_cv_marker;

/* OpenCV's ArUco detector (opencv_contrib 4.6) with its AprilTag 36h11 dictionary, the peer our
 * detector is measured against in `arlux bench track`. refine: 0 none, 1 sub-pixel corners, 2
 * ArUco's AprilTag-2 quad fitting. Up to max markers; *count gets how many were found. */
int ar_cv_aruco_detect(const ar_image *gray, int refine, ar_cv_marker *out, int max, int *count);

/* cv::imread of a float image (EXR) into a new RGBF image (caller frees with ar_image_free). Used
 * for DWAA/DWAB EXR files, which OpenEXR 3.1's C API cannot decompress. */
int ar_cv_read_float_image(const char *path, ar_image *rgbf);

/* Drawing on an RGB8 image with OpenCV's imgproc (anti-aliased; sub-pixel positions in OpenCV's pixel
 * convention): a line, a circle (thickness < 0: filled), text whose baseline starts at `at` (Hershey
 * simplex, about height_px tall, outlined in black so that it reads on any background). AR_EINVAL for
 * another format or a position that is not finite. */
int ar_cv_draw_line(ar_image *rgb8, const double a[2], const double b[2], const uint8_t rgb[3], int thickness);
int ar_cv_draw_circle(ar_image *rgb8, const double c[2], double radius, const uint8_t rgb[3], int thickness);
int ar_cv_draw_text(ar_image *rgb8, const double at[2], const char *text, double height_px, const uint8_t rgb[3]);
/* Plain text on a GRAY8 page (a printed board's ids and captions): OpenCV's Hershey simplex of about
 * height_px, its baseline at at[1], starting at at[0] or, right_aligned, ending there; in grey value. */
int ar_cv_draw_page_text(ar_image *gray8, const double at[2], const char *text, double height_px, bool right_aligned,
                         uint8_t value);

#ifdef __cplusplus
}
#endif
#endif
