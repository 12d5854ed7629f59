/* arlux calib intrinsics: a camera's intrinsics from views of an AprilTag board or a chessboard, in
 * a session's stream or in images, written as an OpenCV calibration file. */
#include "cli.h"

#include "arcalib.h"
#include "arcapture.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct intrinsics_args {
  const char *board, *out, *stream, *model;
  long every, min_tags;
  int chess_cols, chess_rows; /* inner corners; 0: the AprilTag board */
  double max_rms, square;
  bool json;
  char **inputs;
  int n_inputs;
} intrinsics_args;

static int parse(int argc, char **argv, intrinsics_args *a) {
  *a = (intrinsics_args){.stream = "scene", .model = "pinhole", .every = 1, .min_tags = 4, .max_rms = 1.0};
  a->inputs = calloc((size_t)argc, sizeof(char *));
  if (!a->inputs) return ar_cli_fail("calib", "out of memory");
  for (int i = 2; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(&ar_cmd_calib, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    bool has_value = i + 1 < argc;
    char *end;
    if (strcmp(s, "--json") == 0) a->json = true;
    else if (strcmp(s, "--board") == 0 && has_value) a->board = argv[++i];
    else if (strcmp(s, "--out") == 0 && has_value) a->out = argv[++i];
    else if (strcmp(s, "--stream") == 0 && has_value) a->stream = argv[++i];
    else if (strcmp(s, "--model") == 0 && has_value) a->model = argv[++i];
    else if (strcmp(s, "--chessboard") == 0 && has_value) {
      char x;
      if (sscanf(argv[++i], "%d%c%d", &a->chess_cols, &x, &a->chess_rows) != 3 || (x != 'x' && x != 'X') ||
          a->chess_cols < 2 || a->chess_rows < 2 || a->chess_cols > 50 || a->chess_rows > 50)
        return ar_cli_usage_error("calib", "--chessboard must be COLSxROWS inner corners, e.g. 9x6");
    } else if (strcmp(s, "--square") == 0 && has_value) {
      a->square = strtod(argv[++i], &end);
      if (*end || !(a->square > 0 && a->square < 10)) return ar_cli_usage_error("calib", "--square must be metres > 0");
    }
    else if (strcmp(s, "--every") == 0 && has_value) {
      if (!ar_cli_parse_int(argv[++i], 1, 1000000, &a->every)) return ar_cli_usage_error("calib", "--every must be >= 1");
    } else if (strcmp(s, "--min-tags") == 0 && has_value) {
      if (!ar_cli_parse_int(argv[++i], 1, 1000, &a->min_tags)) return ar_cli_usage_error("calib", "--min-tags must be >= 1");
    } else if (strcmp(s, "--max-rms") == 0 && has_value) {
      a->max_rms = strtod(argv[++i], &end);
      if (*end || !(a->max_rms > 0)) return ar_cli_usage_error("calib", "--max-rms must be a number of pixels > 0");
    } else if (s[0] == '-') return ar_cli_usage_error("calib", "unknown option '%s'", s);
    else a->inputs[a->n_inputs++] = argv[i];
  }
  if (strcmp(a->model, "pinhole") && strcmp(a->model, "rational") && strcmp(a->model, "fisheye"))
    return ar_cli_usage_error("calib", "--model must be pinhole, rational or fisheye");
  if (!a->out || a->n_inputs == 0) return ar_cli_usage_error("calib", "intrinsics needs --out FILE and a session or images");
  if (!a->chess_cols != !(a->square > 0)) return ar_cli_usage_error("calib", "--chessboard and --square go together");
  if (a->chess_cols && a->board) return ar_cli_usage_error("calib", "--board and --chessboard exclude each other");
  return -1;
}

typedef struct collector {
  const intrinsics_args *a;
  ar_board board;
  ar_detector *det;
  ar_calib_views views;
  ar_image gray;
  int width, height, seen, skipped;
} collector;

/* The target's points in the image as a view: AR_ERANGE (not enough of it) or AR_EEXIST (a repeat
 * of view *earlier), both named by the caller. */
static int add_view(collector *c, const char *name, int *earlier) {
  const intrinsics_args *a = c->a;
  if (a->chess_cols) {
    double corners[2 * 50 * 50];
    bool found;
    if (ar_cv_find_chessboard(&c->gray, a->chess_cols, a->chess_rows, corners, &found) || !found) {
      if (!ar_cli_quiet) fprintf(stderr, "calib: %s skipped: no %dx%d chessboard found whole\n", name, a->chess_cols, a->chess_rows);
      return AR_ERANGE;
    }
    return ar_intrinsics_add_chessboard(&c->views, a->chess_cols, a->chess_rows, a->square, corners, earlier);
  }
  ar_detection det[AR_BOARD_MAX_TAGS];
  int n = 0;
  if (ar_detect(c->det, &c->gray, det, AR_BOARD_MAX_TAGS, &n)) n = 0;
  if (n > AR_BOARD_MAX_TAGS) n = AR_BOARD_MAX_TAGS;
  int rc = ar_intrinsics_add_tags(&c->views, &c->board, det, n, (int)a->min_tags, earlier);
  if (rc == AR_ERANGE && !ar_cli_quiet) fprintf(stderr, "calib: %s skipped: %d board tags found, %ld needed\n", name, n, a->min_tags);
  return rc;
}

/* Finds the target in one image and keeps it as a view, or names why it is skipped. */
static void add_image(collector *c, const char *name, const uint8_t *bytes, size_t size) {
  ar_image_free(&c->gray);
  bool degraded;
  int rc = ar_image_decode(bytes, size, AR_PIX_GRAY8, &c->gray, &degraded);
  c->seen++;
  if (rc || degraded) {
    fprintf(stderr, "calib: %s skipped: %s\n", name, rc ? "not a readable PNG or JPEG image" : "a damaged JPEG (decoded with warnings)");
    c->skipped++;
    return;
  }
  if (!c->width) c->width = c->gray.width, c->height = c->gray.height;
  if (c->gray.width != c->width || c->gray.height != c->height) {
    fprintf(stderr, "calib: %s skipped: %dx%d, not %dx%d like the first image\n", name, c->gray.width, c->gray.height,
            c->width, c->height), c->skipped++;
    return;
  }
  int earlier;
  rc = add_view(c, name, &earlier);
  if (rc == AR_EEXIST && !ar_cli_quiet)
    fprintf(stderr, "calib: %s skipped: the same view as view %d (within 1 px): move the camera or the target\n", name, earlier);
  if (rc) c->skipped++;
}

static int collect_session(collector *c, const char *dir) {
  ar_session s;
  if (ar_session_open(dir, &s)) return ar_cli_fail("calib", "%s: not a readable session", dir);
  int k = ar_session_find_stream(&s, c->a->stream);
  if (k < 0) return ar_cli_fail("calib", "%s: no stream '%s'", dir, c->a->stream);
  ar_frame_reader *r;
  if (ar_frame_reader_open(&r, &s, k)) return ar_cli_fail("calib", "%s: the stream's index cannot be read", dir);
  ar_recorded_frame f;
  for (long i = 0; ar_frame_reader_next(r, &f) == AR_OK; i++)
    if (i % c->a->every == 0) add_image(c, f.filename, f.bytes, f.size);
  ar_frame_reader_close(r);
  return -1;
}

static int collect_images(collector *c) {
  for (int i = 0; i < c->a->n_inputs; i++) {
    uint8_t *bytes = NULL;
    size_t size = 0;
    if (ar_file_read(c->a->inputs[i], &bytes, &size)) {
      free(bytes);
      return ar_cli_fail("calib", "%s: cannot be read", c->a->inputs[i]);
    }
    add_image(c, c->a->inputs[i], bytes, size);
    free(bytes);
  }
  return -1;
}

static void report(const intrinsics_args *a, const collector *c, const ar_intrinsics_result *r) {
  const ar_camera *k = &r->camera;
  if (r->coverage < 0.5)
    fprintf(stderr, "calib: warning: the views cover %.0f %% of the image: the principal point and distortion are "
                    "poorly constrained (move the board into the corners)\n", 100 * r->coverage);
  if (a->json) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "out", a->out);
    cJSON_AddStringToObject(o, "model", a->model);
    cJSON_AddNumberToObject(o, "images", c->seen);
    cJSON_AddNumberToObject(o, "views_used", r->views_used);
    cJSON_AddNumberToObject(o, "rms_px", r->rms);
    double K[4] = {k->fx, k->fy, k->cx, k->cy};
    cJSON_AddItemToObject(o, "fx_fy_cx_cy", cJSON_CreateDoubleArray(K, 4));
    cJSON_AddItemToObject(o, "distortion", cJSON_CreateDoubleArray(k->dist, 8));
    cJSON_AddItemToObject(o, "view_rms_px", cJSON_CreateDoubleArray(r->view_rms, c->views.views));
    cJSON_AddNumberToObject(o, "coverage", r->coverage);
    cJSON_AddNumberToObject(o, "max_tilt_deg", r->max_tilt_deg);
    ar_cli_print_json(o);
    return;
  }
  printf("%s: %s, %d of %d views, rms %.3f px; fx %.2f fy %.2f cx %.2f cy %.2f; coverage %.0f %% of the image, "
         "tilts up to %.0f deg\n",
         a->out, a->model, r->views_used, c->views.views, r->rms, k->fx, k->fy, k->cx, k->cy, 100 * r->coverage,
         r->max_tilt_deg);
}

static int calibrate_and_write(const intrinsics_args *a, collector *c) {
  if (c->views.views < 3)
    return ar_cli_fail("calib", "%d usable views of the target in %d images: at least 3 are needed", c->views.views, c->seen);
  ar_intrinsics_desc d = {.model = strcmp(a->model, "fisheye") ? AR_CAMERA_PINHOLE : AR_CAMERA_FISHEYE,
                          .rational = strcmp(a->model, "rational") == 0};
  ar_intrinsics_result *r = malloc(sizeof *r);
  if (!r) return ar_cli_fail("calib", "out of memory");
  int status = -1;
  if (ar_intrinsics_calibrate(&c->views, c->width, c->height, &d, r))
    status = ar_cli_fail("calib", "the calibration failed (see the message above)");
  else if (r->rms > a->max_rms)
    status = ar_cli_fail("calib", "RMS %.3f px is over --max-rms %.3f px: %s not written", r->rms, a->max_rms, a->out);
  else if (ar_cv_write_camera(a->out, &r->camera, r->rms))
    status = ar_cli_fail("calib", "%s: cannot be written", a->out);
  else
    report(a, c, r), status = EXIT_OK;
  free(r);
  return status;
}

int calib_intrinsics(int argc, char **argv) {
  intrinsics_args a;
  int status = parse(argc, argv, &a);
  collector c = {.a = &a};
  const char *session = a.n_inputs == 1 && ar_cli_is_session(a.inputs[0]) ? a.inputs[0] : NULL;
  char path[AR_PATH_MAX];
  ar_session s;
  bool tags = !a.chess_cols;
  if (status < 0 && tags && !a.board && session && ar_session_open(session, &s) == AR_OK && s.board[0])
    snprintf(path, sizeof path, "%s/%s", session, s.board), a.board = path;
  if (status < 0 && tags && !a.board) status = ar_cli_usage_error("calib", "--board FILE (or --chessboard) is needed for images");
  if (status < 0 && tags && ar_board_load(a.board, &c.board)) status = ar_cli_fail("calib", "%s: not a usable board file", a.board);
  ar_detector_desc dd = {.family = c.board.family, .border_bits = c.board.border_bits};
  if (status < 0 && tags && ar_detector_create(&c.det, &dd)) status = ar_cli_fail("calib", "the tag detector cannot be made");
  if (status < 0) status = session ? collect_session(&c, session) : collect_images(&c);
  if (status < 0) status = calibrate_and_write(&a, &c);
  if (c.det) ar_detector_destroy(c.det);
  ar_image_free(&c.gray);
  ar_calib_views_free(&c.views);
  free(a.inputs);
  return status;
}
