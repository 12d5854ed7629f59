/* arlux calib intrinsics: a camera's intrinsics from views of an AprilTag board or a chessboard, in
 * a session's stream, in images or live from a camera (views taken by themselves when they add
 * something), written as an OpenCV calibration file. */
#include "cli.h"
#include "window.h"

#include "arcalib.h"
#include "arcapture.h"

#include <cJSON.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct intrinsics_args {
  const char *board, *out, *stream, *model, *device, *screenshot, *preview;
  bool window;                 /* --window: the live frames with the coverage laid over them */
  long every, min_tags, views;
  double duration_s;
  int width, height;           /* --size for a device; 0: the driver's */
  int chess_cols, chess_rows; /* inner corners; 0: the AprilTag board */
  double max_rms, square;
  bool json;
  char **inputs;
  int n_inputs;
} intrinsics_args;

static int parse(int argc, char **argv, intrinsics_args *a) {
  *a = (intrinsics_args){.stream = "scene", .model = "pinhole", .every = 1, .min_tags = 4, .max_rms = 1.0,
                         .views = 25, .duration_s = 120};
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
    else if (strcmp(s, "--window") == 0) a->window = true;
    else if (strcmp(s, "--screenshot") == 0 && has_value) a->screenshot = argv[++i], a->window = true;
    else if (strcmp(s, "--preview") == 0 && has_value) {
      a->preview = argv[++i];
      int rc = ar_preview_check_name("calib", a->preview);
      if (rc >= 0) return rc;
    }
    else if (strcmp(s, "--board") == 0 && has_value) a->board = argv[++i];
    else if (strcmp(s, "--out") == 0 && has_value) a->out = argv[++i];
    else if (strcmp(s, "--stream") == 0 && has_value) a->stream = argv[++i];
    else if (strcmp(s, "--model") == 0 && has_value) a->model = argv[++i];
    else if (strcmp(s, "--device") == 0 && has_value) a->device = argv[++i];
    else if (strcmp(s, "--views") == 0 && has_value) {
      if (!ar_cli_parse_int(argv[++i], 3, AR_INTRINSICS_MAX_VIEWS, &a->views)) return ar_cli_usage_error("calib", "--views must be 3..%d", AR_INTRINSICS_MAX_VIEWS);
    } else if (strcmp(s, "--duration") == 0 && has_value) {
      a->duration_s = strtod(argv[++i], &end);
      if (*end || !(a->duration_s > 0)) return ar_cli_usage_error("calib", "--duration must be seconds > 0");
    } else if (strcmp(s, "--size") == 0 && has_value) {
      char x;
      if (sscanf(argv[++i], "%d%c%d", &a->width, &x, &a->height) != 3 || x != 'x' || a->width < 16 || a->height < 16)
        return ar_cli_usage_error("calib", "--size must be WxH");
    }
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
  if (a->window && !a->device) return ar_cli_usage_error("calib", "--window and --screenshot go with --device");
  if (!a->out || (a->n_inputs == 0) == !a->device)
    return ar_cli_usage_error("calib", "intrinsics needs --out FILE and one of: a session, images, --device DEV");
  if (!a->chess_cols != !(a->square > 0)) return ar_cli_usage_error("calib", "--chessboard and --square go together");
  if (a->chess_cols && a->board) return ar_cli_usage_error("calib", "--board and --chessboard exclude each other");
  return -1;
}

typedef struct collector {
  const intrinsics_args *a;
  ar_board board;
  ar_detector *det;
  ar_detector *fine; /* the second pass's, on rectified views: full resolution (no decimation) */
  ar_calib_views views;
  ar_image gray;
  int width, height, seen, skipped;
  bool keep_images;                      /* fisheye with tags: each view's image, for the second pass */
  ar_image kept[AR_INTRINSICS_MAX_VIEWS]; /* view i's grey image */
} collector;

/* The current image as view i's (its buffer reused when the size is the same). */
static void keep_image(collector *c, int i) {
  ar_image *k = &c->kept[i];
  if (k->data && (k->width != c->gray.width || k->height != c->gray.height)) ar_image_free(k);
  if (!k->data && ar_image_alloc(k, AR_PIX_GRAY8, c->gray.width, c->gray.height)) return;
  for (int y = 0; y < c->gray.height; y++) memcpy(ar_image_at(k, 0, y), ar_image_at(&c->gray, 0, y), (size_t)c->gray.width);
}

/* The target's points in the image as a view: AR_ERANGE (not enough of it, named here unless
 * quiet) or AR_EEXIST (a repeat of view *earlier, named by the caller). */
static int add_view(collector *c, const char *name, bool quiet, int *earlier) {
  const intrinsics_args *a = c->a;
  if (a->chess_cols) {
    double corners[2 * 50 * 50];
    bool found;
    if (ar_cv_find_chessboard(&c->gray, a->chess_cols, a->chess_rows, corners, &found) || !found) {
      if (!quiet) fprintf(stderr, "calib: %s skipped: no %dx%d chessboard found whole\n", name, a->chess_cols, a->chess_rows);
      return AR_ERANGE;
    }
    return ar_intrinsics_add_chessboard(&c->views, a->chess_cols, a->chess_rows, a->square, corners, earlier);
  }
  ar_detection det[AR_BOARD_MAX_TAGS];
  int n = 0;
  if (ar_detect(c->det, &c->gray, det, AR_BOARD_MAX_TAGS, &n)) n = 0;
  if (n > AR_BOARD_MAX_TAGS) n = AR_BOARD_MAX_TAGS;
  int rc = ar_intrinsics_add_tags(&c->views, &c->board, det, n, (int)a->min_tags, earlier);
  if (rc == AR_ERANGE && !quiet) fprintf(stderr, "calib: %s skipped: %d board tags found, %ld needed\n", name, n, a->min_tags);
  if (rc == AR_OK && c->keep_images) keep_image(c, c->views.views - 1);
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
  rc = add_view(c, name, ar_cli_quiet, &earlier);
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
    if (ar_input_read(c->a->inputs[i], 0, &bytes, &size)) {
      free(bytes);
      return ar_cli_fail("calib", "%s: cannot be read", c->a->inputs[i]);
    }
    add_image(c, c->a->inputs[i], bytes, size);
    free(bytes);
  }
  return -1;
}

/* >>live from a camera ---------------------------------------------------------------------- */

static volatile sig_atomic_t interrupted;
static void on_interrupt(int sig) { (void)sig, interrupted = 1; }

/* The 10 x 10 cells of the image the views' points fall in. */
static void mark_cells(const ar_calib_views *v, int first_view, int w, int h, bool cells[100], int *count) {
  int start = 0;
  for (int k = 0; k < first_view; k++) start += v->counts[k];
  *count = 0;
  for (int k = first_view, p = start; k < v->views; k++)
    for (int i = 0; i < v->counts[k]; i++, p++) {
      int cx = (int)(10 * v->image[2 * p] / w), cy = (int)(10 * v->image[2 * p + 1] / h);
      if (cx < 0 || cy < 0 || cx > 9 || cy > 9 || cells[10 * cy + cx]) continue;
      cells[10 * cy + cx] = true, ++*count;
    }
}

/* Mean distance (px) between the same target points in views a and b; INFINITY when they share none. */
static double view_distance(const ar_calib_views *v, int a, int b) {
  int sa = 0, sb = 0;
  for (int k = 0; k < a; k++) sa += v->counts[k];
  for (int k = 0; k < b; k++) sb += v->counts[k];
  double sum = 0;
  int n = 0;
  for (int i = sa; i < sa + v->counts[a]; i++)
    for (int j = sb; j < sb + v->counts[b]; j++)
      if (memcmp(v->object + 3 * i, v->object + 3 * j, 3 * sizeof(double)) == 0) {
        sum += hypot(v->image[2 * i] - v->image[2 * j], v->image[2 * i + 1] - v->image[2 * j + 1]), n++;
        break;
      }
  return n ? sum / n : INFINITY;
}

/* A live frame's view is kept when it covers 2 new cells of the image, or when the target has moved
 * by 5 % of the image's diagonal from every view kept (a new distance or angle). */
static bool adds_something(collector *c, bool covered[100]) {
  int last = c->views.views - 1, fresh;
  bool cells[100];
  memcpy(cells, covered, sizeof cells);
  mark_cells(&c->views, last, c->width, c->height, cells, &fresh);
  double nearest = INFINITY, diagonal = hypot(c->width, c->height);
  for (int k = 0; k < last; k++) nearest = fmin(nearest, view_distance(&c->views, last, k));
  if (fresh < 2 && nearest < 0.05 * diagonal) return false;
  memcpy(covered, cells, sizeof cells);
  return true;
}

/* The coverage map, as a terminal overlay: '#' for the cells the views kept have reached. */
static void show_coverage(const collector *c, const bool covered[100], long frame) {
  int n = 0;
  for (int i = 0; i < 100; i++) n += covered[i];
  if (ar_cli_quiet) return;
  fprintf(stderr, "calib: view %d of %ld (frame %ld): coverage %d %%\n", c->views.views, c->a->views, frame, n);
  if (!ar_cli_show_progress()) return;
  for (int y = 0; y < 10; y++) {
    char row[24];
    for (int x = 0; x < 10; x++) row[2 * x] = covered[10 * y + x] ? '#' : '.', row[2 * x + 1] = ' ';
    row[20] = 0;
    fprintf(stderr, "       %s\n", row);
  }
}

/* The live window: each frame with the coverage grid and the target's points found in it. */
typedef struct live_view {
  ar_window *window;
  ar_image shown;
  double points[2 * 4 * AR_BOARD_MAX_TAGS];
  int n_points;
  bool closed;
} live_view;

static void show_frame(collector *c, live_view *lv, const bool covered[100]) {
  if (!lv->window || ar_overlay_from_gray(&c->gray, &lv->shown)) return;
  ar_overlay_coverage(&lv->shown, covered, 10, 10);
  ar_overlay_points(&lv->shown, lv->points, lv->n_points);
  int cells = 0;
  for (int i = 0; i < 100; i++) cells += covered[i];
  char title[96];
  snprintf(title, sizeof title, "arlux calib: %d views, %d %% covered (Esc: enough)", c->views.views, cells);
  lv->closed |= !ar_window_show(lv->window, &lv->shown, title);
}

/* The points of the view just added (the last one), for the window. */
static void remember_points(const collector *c, live_view *lv) {
  int v = c->views.views - 1, start = 0;
  for (int i = 0; i < v; i++) start += c->views.counts[i];
  lv->n_points = c->views.counts[v] < 4 * AR_BOARD_MAX_TAGS ? c->views.counts[v] : 4 * AR_BOARD_MAX_TAGS;
  memcpy(lv->points, c->views.image + 2 * start, sizeof(double) * 2 * (size_t)lv->n_points);
}

/* One live frame: decoded, the target found, kept if it adds something. */
static void add_live_frame(collector *c, const ar_v4l2_format *fmt, const uint8_t *bytes, size_t size, long frame,
                           bool covered[100], live_view *lv) {
  char name[5], label[32];
  bool degraded;
  if (ar_frame_decode(ar_fourcc_name(fmt->fourcc, name), fmt->width, fmt->height, fmt->stride, bytes, size,
                      AR_PIX_GRAY8, &c->gray, &degraded) || degraded)
    return;
  c->width = fmt->width, c->height = fmt->height;
  snprintf(label, sizeof label, "frame %ld", frame);
  int earlier;
  /* frames without the target are the rule while the user moves: not named */
  int rc = add_view(c, label, true, &earlier);
  lv->n_points = 0;
  if (rc == AR_OK) remember_points(c, lv);
  if (rc == AR_OK && !adds_something(c, covered)) {
    c->views.views--; /* not new enough: dropped, its memory reused */
    rc = AR_EEXIST;
  }
  if (rc == AR_OK) show_coverage(c, covered, frame);
  show_frame(c, lv, covered);
}

/* --screenshot: what the window shows at the end, as PNG. */
static void save_screenshot(const intrinsics_args *a, live_view *lv) {
  ar_image img = {0};
  uint8_t *png = NULL;
  size_t size = 0;
  if (ar_window_read(lv->window, &img) || ar_png_encode(&img, &png, &size) || ar_file_write_atomic(a->screenshot, png, size))
    fprintf(stderr, "calib: %s: the window's image could not be written\n", a->screenshot);
  free(png);
  ar_image_free(&img);
}

static int collect_device(collector *c) {
  const intrinsics_args *a = c->a;
  ar_v4l2 *v;
  ar_v4l2_desc d = {.device = a->device, .width = a->width, .height = a->height};
  if (ar_v4l2_open(&v, &d)) return ar_cli_fail("calib", "%s: the camera cannot be opened (see the message above)", a->device);
  ar_v4l2_format fmt;
  ar_v4l2_format_of(v, &fmt);
  bool covered[100] = {false};
  live_view lv = {0};
  if (a->window && ar_window_open(&lv.window, "arlux calib", fmt.width, fmt.height)) {
    ar_v4l2_close(v);
    return ar_cli_fail("calib", "--window: no display to open a window on: it needs a display (a desktop session, or "
                                "xvfb-run); leave out --window");
  }
  signal(SIGINT, on_interrupt);
  int64_t end_ns = ar_now_ns() + (int64_t)(a->duration_s * 1e9);
  const char *why = "enough views";
  long frame = 0;
  while (c->views.views < a->views) {
    ar_frame_meta m;
    const uint8_t *bytes;
    size_t size;
    if (interrupted) { why = "interrupted"; break; }
    if (lv.closed) { why = "the window was closed"; break; }
    if (ar_now_ns() > end_ns) { why = "--duration is over"; break; }
    int rc = ar_v4l2_next(v, &m, &bytes, &size);
    if (rc == AR_EIO) continue;
    if (rc) { why = rc == AR_ETIMEDOUT ? "the camera sent no frame in time" : ar_strerror(rc); break; }
    add_live_frame(c, &fmt, bytes, size, frame++, covered, &lv);
  }
  ar_v4l2_close(v);
  if (lv.window && a->screenshot) save_screenshot(a, &lv);
  if (lv.window && !ar_cli_quiet) fprintf(stderr, "calib: window: %ld frames shown\n", frame);
  ar_window_close(lv.window);
  ar_image_free(&lv.shown);
  signal(SIGINT, SIG_DFL);
  c->seen = (int)frame;
  if (!ar_cli_quiet) fprintf(stderr, "calib: %s: stopped after %ld frames (%s), %d views\n", a->device, frame, why, c->views.views);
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

/* The views again, each board tag found anew in a view rectified through the first solve (the
 * fisheye's bent edges made straight); a tag that is not found so is left out. */
static void refine_views(collector *c, const ar_camera *first, ar_calib_views *out, int *refined, int *lost) {
  *out = (ar_calib_views){0};
  *refined = *lost = 0;
  for (int i = 0; i < c->views.views; i++) {
    ar_detection det[AR_BOARD_MAX_TAGS];
    int n = 0, m = 0, earlier;
    if (!c->kept[i].data || ar_detect(c->det, &c->kept[i], det, AR_BOARD_MAX_TAGS, &n)) continue;
    for (int k = 0; k < n && k < AR_BOARD_MAX_TAGS; k++) {
      if (ar_board_find(&c->board, det[k].id) < 0) continue;
      if (ar_detect_rectified(c->fine, first, &c->kept[i], &det[k]) == AR_OK) det[m++] = det[k], (*refined)++;
      else (*lost)++;
    }
    ar_intrinsics_add_tags(out, &c->board, det, m, (int)c->a->min_tags, &earlier);
  }
}

/* Fisheye with tags: the solve again on corners re-found through the first one; kept when it
 * succeeds (*r replaced). */
static void second_pass(collector *c, const ar_intrinsics_desc *d, ar_intrinsics_result *r) {
  ar_calib_views again;
  int refined, lost;
  refine_views(c, &r->camera, &again, &refined, &lost);
  ar_intrinsics_result *r2 = malloc(sizeof *r2);
  double fx = r->camera.fx, fy = r->camera.fy;
  ar_camera first = r->camera;
  ar_intrinsics_desc from = *d;
  from.start = &first;
  if (r2 && again.views >= AR_INTRINSICS_MIN_VIEWS && ar_intrinsics_calibrate(&again, c->width, c->height, &from, r2) == AR_OK) {
    *r = *r2;
    ar_calib_views_free(&c->views);
    c->views = again, again = (ar_calib_views){0};
    if (!ar_cli_quiet)
      fprintf(stderr, "calib: fisheye: %d tags found again in views rectified through the first solve (%d not): "
                      "fx %.2f -> %.2f, fy %.2f -> %.2f\n", refined, lost, fx, r->camera.fx, fy, r->camera.fy);
  } else if (!ar_cli_quiet) {
    fprintf(stderr, "calib: fisheye: the second pass on rectified views failed; the first solve is kept\n");
  }
  ar_calib_views_free(&again);
  free(r2);
}

static int calibrate_and_write(const intrinsics_args *a, collector *c) {
  if (c->views.views < AR_INTRINSICS_MIN_VIEWS)
    return ar_cli_fail("calib", "%d usable views of the target in %d images: at least %d are needed", c->views.views,
                       c->seen, AR_INTRINSICS_MIN_VIEWS);
  ar_intrinsics_desc d = {.model = strcmp(a->model, "fisheye") ? AR_CAMERA_PINHOLE : AR_CAMERA_FISHEYE,
                          .rational = strcmp(a->model, "rational") == 0};
  ar_intrinsics_result *r = malloc(sizeof *r);
  if (!r) return ar_cli_fail("calib", "out of memory");
  int status = -1;
  int rc = ar_intrinsics_calibrate(&c->views, c->width, c->height, &d, r);
  if (!rc && c->keep_images) second_pass(c, &d, r), second_pass(c, &d, r);
  if (rc)
    status = ar_cli_fail("calib", "the calibration failed (see the message above)");
  else if (r->rms > a->max_rms)
    status = ar_cli_fail("calib", "RMS %.3f px is over --max-rms %.3f px: %s not written", r->rms, a->max_rms, a->out);
  else if (ar_cv_write_camera(a->out, &r->camera, r->rms))
    status = ar_cli_fail("calib", "%s: cannot be written", a->out);
  else
    report(a, c, r), status = EXIT_OK;
  if (status == EXIT_OK && a->preview) {
    ar_image picture = {0};
    if (ar_preview_intrinsics(&c->views, r, c->width, c->height, &picture) || ar_preview_write(a->preview, &picture))
      status = ar_cli_fail("calib", "%s: the picture was not made", a->preview);
    ar_image_free(&picture);
  }
  free(r);
  return status;
}

/* Without --board: the session's own board, else board.yaml beside --out (calib/board.yaml for
 * --out calib/scene.yaml, as the README's camera path lays them out). */
static int default_board(intrinsics_args *a, const char *session, ar_session *s, char *path, size_t size) {
  if (session && ar_session_open(session, s) == AR_OK && s->board[0]) {
    snprintf(path, size, "%s/%s", session, s->board);
    a->board = path;
    return -1;
  }
  const char *slash = a->out ? strrchr(a->out, '/') : NULL;
  snprintf(path, size, "%.*sboard.yaml", slash ? (int)(slash - a->out + 1) : 0, a->out ? a->out : "");
  if (access(path, F_OK) == 0) {
    a->board = path;
    if (!ar_cli_quiet) fprintf(stderr, "calib: the board of %s (no --board given)\n", path);
    return -1;
  }
  if (session) return ar_cli_usage_error("calib", "--board FILE (or --chessboard COLSxROWS) is needed: %s names no board file "
                                        "and there is no %s", session, path);
  return ar_cli_usage_error("calib", "--board FILE (or --chessboard COLSxROWS) is needed: there is no %s beside --out", path);
}

int calib_intrinsics(int argc, char **argv) {
  intrinsics_args a;
  int status = parse(argc, argv, &a);
  collector c = {.a = &a};
  const char *session = a.n_inputs == 1 && ar_cli_is_session(a.inputs[0]) ? a.inputs[0] : NULL;
  char path[AR_PATH_MAX];
  ar_session s;
  bool tags = !a.chess_cols;
  if (status < 0 && tags && !a.board) status = default_board(&a, session, &s, path, sizeof path);
  if (status < 0 && tags && ar_board_load(a.board, &c.board)) status = ar_cli_fail("calib", "%s: not a usable board file", a.board);
  /* a fisheye's tags are small off its axis: found at full resolution (decimated they are missed,
   * and the principal point is then held by fewer of them) */
  bool fisheye = strcmp(a.model, "fisheye") == 0;
  ar_detector_desc dd = {.family = c.board.family, .border_bits = c.board.border_bits, .decimate = fisheye ? 1 : 0};
  ar_detector_desc fine = dd;
  fine.decimate = 1;
  if (status < 0 && tags && (ar_detector_create(&c.det, &dd) || ar_detector_create(&c.fine, &fine)))
    status = ar_cli_fail("calib", "the tag detector cannot be made");
  c.keep_images = tags && fisheye;
  if (status < 0) status = a.device ? collect_device(&c) : session ? collect_session(&c, session) : collect_images(&c);
  if (status < 0) status = calibrate_and_write(&a, &c);
  if (c.det) ar_detector_destroy(c.det);
  if (c.fine) ar_detector_destroy(c.fine);
  ar_image_free(&c.gray);
  for (int i = 0; i < AR_INTRINSICS_MAX_VIEWS; i++) ar_image_free(&c.kept[i]);
  ar_calib_views_free(&c.views);
  free(a.inputs);
  return status;
}
