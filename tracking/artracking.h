/* artracking: AprilTag boards (layouts, tag patterns, board files). Detection, PnP and the
 * temporal filter come with the tracking issue. */
#ifndef ARTRACKING_H
#define ARTRACKING_H

#include "arcore.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AR_BOARD_MAX_TAGS 1024

typedef struct ar_board_tag {
  int id;
  double center[2]; /* board frame, metres */
  double size;      /* side of the black square, metres */
  double rotation;  /* about z, radians */
} ar_board_tag;

/* A board: a set of tags of one family on a plane, board frame z up out of the print. */
typedef struct ar_board {
  char family[32]; /* "tag36h11" */
  int border_bits; /* 1 for standard AprilTags, 2 for Kalibr AprilGrids */
  int n_tags;
  ar_board_tag tags[AR_BOARD_MAX_TAGS];
  /* When built from an AprilGrid: its parameters (cols 0 otherwise). */
  int grid_cols, grid_rows, grid_first_id;
  double grid_tag_size, grid_spacing; /* metres; spacing as a fraction of the tag size */
} ar_board;

/* A Kalibr AprilGrid: tag (col c, row r) has id first_id + r * cols + c, its black square's
 * lower-left corner at (c, r) * size * (1 + spacing). */
int ar_board_make_grid(ar_board *board, const char *family, int border_bits, int cols, int rows,
                       double tag_size, double spacing, int first_id);
/* The 4 corners of tag i's black square in the board frame, counter-clockwise seen from +z,
 * starting at its lower left (x, y, 0), as AprilTag reports them (p[0..3]). */
void ar_board_tag_corners(const ar_board *board, int i, double corners[4][3]);
/* Axis-aligned bounds of all tags' black squares (metres): min x, min y, max x, max y. */
void ar_board_bounds(const ar_board *board, double bounds[4]);
/* Writes the board file (YAML, Kalibr AprilGrid keys plus tagFamily, borderBits, firstId).
 * *text is malloc'ed. */
int ar_board_to_yaml(const ar_board *board, char **text);

/* A tag's printed pattern: cells of side size / (width_at_border) on a total_width grid,
 * true = black. Row 0 is the top of the printed tag (largest board y). */
typedef struct ar_tag_pattern {
  int total_width;     /* cells across the pattern, white rim included */
  int width_at_border; /* cells across the black square */
  unsigned char black[16][16];
} ar_tag_pattern;

/* The pattern of a tag id of a family, from libapriltag's code book. */
int ar_tag_pattern_get(const char *family, int border_bits, int id, ar_tag_pattern *out);

/* Reads a board file (YAML): Kalibr AprilGrid keys (target_type: aprilgrid, tagCols, tagRows,
 * tagSize, tagSpacing) plus tagFamily, borderBits, firstId; or an explicit `tags:` list of
 * {id, center: [x, y], size, rotation (degrees)}. Errors name the file and key. */
int ar_board_load(const char *path, ar_board *board);
/* Index of the tag with this id, or -1. */
int ar_board_find(const ar_board *board, int id);

/* >>printable boards ------------------------------------------------------------------------ */

typedef enum ar_print_format { AR_PRINT_PDF, AR_PRINT_SVG, AR_PRINT_PNG } ar_print_format;

typedef struct ar_print_desc {
  ar_print_format format;
  const char *paper; /* "a4" (default), "a3", "a2", "a1", "a0", "letter", "legal", "tabloid", or "fit" (a
                        page of the board's size with its margins); turned landscape when the board fits so */
  int dpi;           /* PNG only; 0: 300 */
} ar_print_desc;

/* Draws the board at true scale on the paper, centred, with a 100 mm scale bar (50 mm if the
 * paper is too small), each tag's id under it, the board frame's origin and axes, and the board's
 * parameters in the margin, so that a printout can be checked with a ruler: PDF or SVG, written
 * atomically. AR_ERANGE when the board does not fit (the message names the smallest paper that does). */
int ar_board_print(const ar_board *board, const ar_print_desc *desc, const char *path);
/* The page's size (mm, as turned) that ar_board_print would draw. */
int ar_board_page(const ar_board *board, const ar_print_desc *desc, double *width_mm, double *height_mm);
/* A paper name ar_print_desc takes. */
bool ar_print_paper_known(const char *name);
/* The same page as an 8-bit grey raster at desc->dpi (scale bar, origin axes; no text); caller frees. */
int ar_board_raster(const ar_board *board, const ar_print_desc *desc, ar_image *gray);

/* >>detection ------------------------------------------------------------------------------- */

/* libapriltag's parameters, exposed. Zero fields mean libapriltag's defaults except where noted. */
typedef struct ar_detector_desc {
  const char *family;  /* "tag36h11" (default), "tag25h9", "tag16h5" */
  int border_bits;     /* 1 (default), or 2 for Kalibr AprilGrids: the same codes, a 2-cell border */
  double decimate;     /* quad_decimate; 0: 2 */
  double blur;         /* quad_sigma */
  bool no_refine_edges;/* refine_edges is on unless set */
  int threads;         /* 0: 1 */
  int max_hamming;     /* bits corrected; 0: 2 (the library's default) */
  bool deglitch;       /* deglitch the thresholded image (always on for 2-cell borders) */
} ar_detector_desc;

typedef struct ar_detection {
  int id;
  int hamming;
  double margin;
  double corners[4][2]; /* pixels, OpenCV's convention (centre of pixel 0 at 0), AprilTag's order */
} ar_detection;

typedef struct ar_detector ar_detector;

int ar_detector_create(ar_detector **out, const ar_detector_desc *desc);
void ar_detector_destroy(ar_detector *d);
/* Detects tags in an 8-bit grey image (sides of at least 5 pixels: libapriltag crashes on
 * smaller). Writes up to max detections; *count gets how many were found in all. AprilTag puts
 * pixel centres at +0.5; the corners are converted here, once, to OpenCV's convention. */
int ar_detect(ar_detector *d, const ar_image *gray, ar_detection *out, int max, int *count);
/* As ar_detect inside a rectangle of the image (clipped to it); corners in full-image pixels. */
int ar_detect_region(ar_detector *d, const ar_image *gray, const int rect[4], ar_detection *out, int max,
                     int *count);
/* Finds tag d again in a perspective view aimed at it through cam's model (a calibrated, strongly
 * distorted lens: a fisheye bends the tag's edges, and the straight-line fits put its corners a
 * fraction of a pixel off). On AR_OK d's corners are replaced; AR_ENOTFOUND when the view does not
 * show it within 2 px of where it was, AR_EDOMAIN when the model cannot take its corners. */
int ar_detect_rectified(ar_detector *det, const ar_camera *cam, const ar_image *gray, ar_detection *d);
/* The rectangle (x, y, w, h) where the board should appear for pose T, grown by margin (a fraction
 * of its size, plus 16 px); false when it does not project into the image. */
bool ar_board_predict_window(const ar_board *board, const ar_camera *cam, const ar_pose *T, double margin,
                             int rect[4]);

/* >>pose ------------------------------------------------------------------------------------ */

typedef struct ar_board_pose {
  bool valid;            /* false: "no pose" */
  ar_pose T_cam_board;
  double rms_px;         /* reprojection RMS over the corners used */
  double covariance[36]; /* of (small rotation in the camera frame, translation), row-major, rad and m */
  int tags;              /* tags used */
  int rejected;          /* tags dropped as outliers */
  int n_solutions;       /* 2 when one tag leaves the ambiguity of IPPE */
  ar_pose alternative;   /* the second solution when n_solutions == 2 */
  double alternative_rms_px;
  char no_pose[96];      /* why there is none ("no tag of the board among 3 detections", ...); "" with a pose */
} ar_board_pose;

/* All corners of all board tags seen go into one PnP (IPPE start, LM refinement), with tags whose
 * corners reproject worse than max(3 x RMS, outlier_px) dropped and the solve repeated. Corners are
 * undistorted with the camera's own model (pinhole or fisheye). The pose is finite with
 * det(R) = +1, or valid is false. */
int ar_board_estimate_pose(const ar_board *board, const ar_camera *cam, const ar_detection *det,
                           int n, double outlier_px, ar_board_pose *out);
/* The board's tags that lie wholly inside the image (2 px in) in front of the camera at pose T, and of
 * them how many are not among the n detections (*unseen; may be NULL): how many a detection missed. */
int ar_board_tags_in_view(const ar_board *b, const ar_camera *cam, const ar_pose *T, const ar_detection *det, int n,
                          int *unseen);
/* Detection and pose as `arlux track` does them: at the detector's decimation, then, when a tag of
 * the board in view was not found and the decimation is above 1, once more at full resolution (the
 * more tags kept). *unseen: the board's tags in view still not found (0 without a pose). */
int ar_detect_board(ar_detector *d, const ar_image *gray, const ar_board *b, const ar_camera *cam, ar_detection *det,
                    int max, int *n, ar_board_pose *pose, int *unseen);


/* >>over time ------------------------------------------------------------------------------- */

enum ar_track_state { AR_TRACK_NONE = 0, AR_TRACK_TRACKING, AR_TRACK_LOST, AR_TRACK_REACQUIRED };

/* The drawn pose over time: a One-Euro filter (Casiez et al. 2012) on SE(3) whose speed is measured
 * where the user sees it, in pixels at the object's points. Each frame the measured pose's points are
 * projected beside the filtered pose's; their largest distance beyond the measurement's noise (still_px
 * plus twice what its covariance leaves uncertain at the points, plus the distance to the other IPPE
 * solution where the tags cannot tell the two apart, remembered for about 2 s) over the frame time is the image
 * speed, and the cut-off rises with it as min_cutoff_hz + speed / (2 pi lag_px). The step towards the
 * measurement then leaves at most lag_px plus the noise behind it, whatever the speed: a still camera,
 * or a pose its tags leave loose (a single tag seen squarely), is smoothed at min_cutoff_hz, a moving
 * one followed. Rotation and translation take the same step, so the object's points move together.
 * It also resolves IPPE's two-fold ambiguity of a single tag by the pose it expects. */
enum ar_pose_filter { AR_POSE_FILTER_ADAPTIVE = 0, AR_POSE_FILTER_NONE };
const char *ar_pose_filter_name(enum ar_pose_filter f);
/* "adaptive" or "none"; false for anything else. */
bool ar_pose_filter_parse(const char *name, enum ar_pose_filter *out);

#define AR_POSE_TRACKER_POINTS 8
typedef struct ar_pose_tracker {
  enum ar_pose_filter filter; /* 0: adaptive; AR_POSE_FILTER_NONE draws each measurement as it is */
  double focal_px;      /* to measure motion in pixels; 0: 800 */
  int n_points;         /* the points whose image motion counts (board frame, m); 0: a 20 cm cube on the origin */
  double points[AR_POSE_TRACKER_POINTS][3];
  double lag_px;        /* the most the drawn pose trails a moving measurement (beyond the noise); 0: 0.1 */
  double still_px;      /* motion within this (and the covariance's reach) is noise; 0: 0.1 */
  double min_cutoff_hz; /* the cut-off of a still camera; 0: 0.3 */
  double lost_after_s;  /* no pose for this long: lost; 0: 0.5 */
  /* state */
  enum ar_track_state state;
  bool have;
  int64_t last_t_ns, last_seen_ns;
  ar_pose filtered;
  double image_speed_px_s; /* the last step's image speed */
  double noise_px;         /* the last step's noise allowance at the points */
  double ambiguity_px;     /* the spread of IPPE's two solutions lately (a single tag seen squarely) */
} ar_pose_tracker;

/* A tracker for a camera and a board: the focal length from the camera, the points the corners of the
 * board's tags' bounds and the same 10 cm above them (where objects stand). */
void ar_pose_tracker_init(ar_pose_tracker *t, const ar_camera *cam, const ar_board *board, enum ar_pose_filter filter);
/* How far apart (px, the largest over the tracker's points) two poses put the points, through a pinhole of the tracker's focal length. */
double ar_pose_tracker_image_distance(const ar_pose_tracker *t, const ar_pose *a, const ar_pose *b);

typedef struct ar_tracked_pose {
  enum ar_track_state state;
  bool valid;
  ar_pose raw, filtered; /* raw: the measurement chosen (after the ambiguity) */
  bool ambiguity_resolved_by_prior; /* the second IPPE solution was closer to the expected pose */
} ar_tracked_pose;

void ar_pose_track(ar_pose_tracker *t, const ar_board_pose *measured, int64_t t_ns, ar_tracked_pose *out);
const char *ar_track_state_name(enum ar_track_state s);

#ifdef __cplusplus
}
#endif
#endif
