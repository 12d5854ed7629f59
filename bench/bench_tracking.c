/* arlux bench track: tag decimation against pose error and time, on a synthetic session with truth
 * (640x480, noise, MJPEG); the pose and filter's share of the time; our detector against the peer,
 * OpenCV's ArUco detector with its AprilTag 36h11 dictionary, on the same frames: recall, corner
 * error against the projected truth, ms; the drawn pose's lag against its shake on a hand-held
 * camera with jerks. Jitter: the spread of the pose's error against the truth (a moving camera's own
 * motion is not jitter). */
#include "arbench.h"
#include "bench_common.h"

#include "arcapture.h"
#include "arsynth.h"
#include "artracking.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <ftw.h>
#include <unistd.h>

#define FRAMES 40

typedef struct frame_data {
  ar_image gray;
  ar_pose truth;
} frame_data;

static int load_frames(const char *dir, frame_data *f, ar_board *board, ar_camera *cam) {
  char path[1024];
  snprintf(path, sizeof path, "%s/board.yaml", dir);
  if (ar_board_load(path, board)) return 1;
  snprintf(path, sizeof path, "%s/calib/scene.yaml", dir);
  if (ar_cv_read_camera(path, cam)) return 1;
  snprintf(path, sizeof path, "%s/truth/scene_poses.csv", dir);
  ar_pose_file truth;
  if (ar_pose_file_read(path, &truth)) return 1;
  int rc = 0;
  for (int k = 0; k < FRAMES && !rc; k++) {
    const ar_pose *T = ar_pose_file_find(&truth, (uint64_t)k);
    if (!T) rc = 1;
    else f[k].truth = *T;
    snprintf(path, sizeof path, "%s/scene/%06d.jpg", dir, k);
    uint8_t *bytes;
    size_t size;
    bool degraded;
    memset(&f[k].gray, 0, sizeof f[k].gray);
    if (!rc && ar_input_read(path, 0, &bytes, &size)) rc = 1;
    if (!rc) ar_jpeg_decode(bytes, size, AR_PIX_GRAY8, &f[k].gray, &degraded), free(bytes);
  }
  ar_pose_file_free(&truth);
  return rc;
}

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw) {
  (void)st, (void)flag, (void)ftw;
  return remove(path);
}

/* A temporary session: preset, size, distance; its frames and truth loaded. */
static int synth_frames(const char *preset, int width, int height, double distance, frame_data *f, ar_board *board,
                        ar_camera *cam, char *dir, size_t size) {
  snprintf(dir, size, "%s/arlux-bench-track-XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
  if (!mkdtemp(dir)) return 1;
  size_t n = strlen(dir);
  snprintf(dir + n, size - n, "/s");
  ar_synth_options opt = {.out_dir = dir, .preset = preset, .frames = FRAMES, .seed = 3, .probe_latency = -1,
                          .scene_width = width, .scene_height = height, .distance = distance};
  int rc = ar_synth_run(&opt, NULL, NULL) || load_frames(dir, f, board, cam);
  *strrchr(dir, '/') = 0;
  return rc;
}

static void free_frames(frame_data *f, const char *dir) {
  for (int k = 0; k < FRAMES; k++) ar_image_free(&f[k].gray);
  nftw(dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS);
}

typedef struct run_result {
  double tags, det_ms, pose_ms, t_err, r_err, jitter_raw[2], jitter_filtered[2];
  int posed;
} run_result;

static double spread(double (*v)[3], int n) {
  double m[3] = {0}, ss = 0;
  for (int k = 0; k < n; k++)
    for (int i = 0; i < 3; i++) m[i] += v[k][i] / n;
  for (int k = 0; k < n; k++)
    for (int i = 0; i < 3; i++) ss += (v[k][i] - m[i]) * (v[k][i] - m[i]);
  return sqrt(ss / n);
}

/* A pose's error against the truth: translation (m) and rotation vector of truth^-1 T (rad). Their
 * spread over the frames is the jitter, on a moving camera as on a still one (the spread of the pose
 * itself would be the trajectory's own motion). */
static void error_against(const ar_pose *T, const ar_pose *truth, double t[3], double r[3]) {
  ar_pose inv, d;
  ar_pose_inverse(&inv, truth);
  ar_pose_compose(&d, &inv, T);
  ar_pose_to_rvec(&d, r);
  for (int i = 0; i < 3; i++) t[i] = T->t[i] - truth->t[i];
}

/* Detection (full frame, or in the window the previous pose predicts), pose and filter per frame. */
static void run(const frame_data *f, const ar_board *board, const ar_camera *cam, double decimate, bool window,
                run_result *r) {
  memset(r, 0, sizeof *r);
  ar_detector *d;
  ar_detector_desc desc = {.decimate = decimate};
  if (ar_detector_create(&d, &desc)) return;
  ar_pose_tracker tracker = {0};
  static double raw_t[FRAMES][3], raw_r[FRAMES][3], filt_t[FRAMES][3], filt_r[FRAMES][3];
  bool have = false;
  ar_pose last;
  for (int k = 0; k < FRAMES; k++) {
    ar_detection det[64];
    int n = 0, rect[4];
    int64_t t0 = ar_now_ns();
    bool in_window = window && have && ar_board_predict_window(board, cam, &last, 0.2, rect) &&
                     ar_detect_region(d, &f[k].gray, rect, det, 64, &n) == AR_OK && n >= 2;
    if (!in_window) ar_detect(d, &f[k].gray, det, 64, &n);
    int64_t t1 = ar_now_ns();
    ar_board_pose pose;
    ar_board_estimate_pose(board, cam, det, n < 64 ? n : 64, 0, &pose);
    ar_tracked_pose tp;
    ar_pose_track(&tracker, &pose, k * 33333333LL, &tp);
    int64_t t2 = ar_now_ns();
    r->det_ms += (double)(t1 - t0) * 1e-6 / FRAMES, r->pose_ms += (double)(t2 - t1) * 1e-6 / FRAMES;
    r->tags += (double)n / FRAMES;
    if (!pose.valid) continue;
    have = true, last = pose.T_cam_board;
    r->t_err += ar_pose_translation_distance(&pose.T_cam_board, &f[k].truth) * 1000;
    r->r_err += ar_pose_rotation_angle(&pose.T_cam_board, &f[k].truth) * 180 / M_PI;
    error_against(&tp.raw, &f[k].truth, raw_t[r->posed], raw_r[r->posed]);
    error_against(&tp.filtered, &f[k].truth, filt_t[r->posed], filt_r[r->posed]);
    r->posed++;
  }
  if (r->posed) r->t_err /= r->posed, r->r_err /= r->posed;
  if (r->posed > 10) { /* after the filter settles */
    r->jitter_raw[0] = spread(raw_t + 10, r->posed - 10) * 1000, r->jitter_raw[1] = spread(raw_r + 10, r->posed - 10) * 180 / M_PI;
    r->jitter_filtered[0] = spread(filt_t + 10, r->posed - 10) * 1000;
    r->jitter_filtered[1] = spread(filt_r + 10, r->posed - 10) * 180 / M_PI;
  }
  ar_detector_destroy(d);
}

static void row(bench_out *b, const char *table, int w, int h, double dec, bool window, double dist, const run_result *r) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "table", table);
  cJSON_AddNumberToObject(o, "width_px", w);
  cJSON_AddNumberToObject(o, "height_px", h);
  cJSON_AddNumberToObject(o, "decimate", dec);
  cJSON_AddBoolToObject(o, "window", window);
  if (dist > 0) cJSON_AddNumberToObject(o, "distance_m", dist);
  cJSON_AddNumberToObject(o, "tags", r->tags);
  cJSON_AddNumberToObject(o, "posed", r->posed);
  cJSON_AddNumberToObject(o, "error_mm", r->t_err);
  cJSON_AddNumberToObject(o, "rotation_error_deg", r->r_err);
  cJSON_AddNumberToObject(o, "ms", r->det_ms + r->pose_ms);
  cJSON_AddNumberToObject(o, "detect_ms", r->det_ms);
  cJSON_AddNumberToObject(o, "pose_filter_ms", r->pose_ms);
  cJSON_AddNumberToObject(o, "jitter_raw_mm", r->jitter_raw[0]);
  cJSON_AddNumberToObject(o, "jitter_raw_deg", r->jitter_raw[1]);
  cJSON_AddNumberToObject(o, "jitter_filtered_mm", r->jitter_filtered[0]);
  cJSON_AddNumberToObject(o, "jitter_filtered_deg", r->jitter_filtered[1]);
  char text[320];
  if (dist > 0)
    snprintf(text, sizeof text, "still at %.1f m, %dx%d, decimate %.1f: jitter %.4f mm %.4f deg raw, %.4f mm %.4f deg filtered; error %.3f mm",
             dist, w, h, dec, r->jitter_raw[0], r->jitter_raw[1], r->jitter_filtered[0], r->jitter_filtered[1], r->t_err);
  else
    snprintf(text, sizeof text, "%4dx%-4d decimate %.1f%s: %4.1f tags, %2d/%d posed, error %.3f mm %.4f deg, detect %.2f ms + pose and filter %.3f ms (%.1f %%)",
             w, h, dec, window ? " window" : "       ", r->tags, r->posed, FRAMES, r->t_err, r->r_err, r->det_ms, r->pose_ms,
             100 * r->pose_ms / r->det_ms);
  bench_row(b, o, text);
}

/* >>the peer ---------------------------------------------------------------------------------- */

typedef struct peer_result {
  double recall, corner_px, ms;
  long found, visible;
} peer_result;

/* The board's tags wholly in the image at the true pose, their projected corners. */
static int visible_tags(const ar_board *b, const ar_camera *cam, const ar_pose *T, int *ids, double (*px)[4][2]) {
  int n = 0;
  for (int i = 0; i < b->n_tags; i++) {
    double c[4][3];
    bool in = true;
    ar_board_tag_corners(b, i, c);
    for (int k = 0; k < 4 && in; k++) {
      double p[3];
      ar_pose_apply(T, c[k], p);
      in = ar_camera_project(cam, p, px[n][k]) == AR_OK && px[n][k][0] > 0 && px[n][k][1] > 0 &&
           px[n][k][0] < cam->width - 1 && px[n][k][1] < cam->height - 1;
    }
    if (in) ids[n++] = b->tags[i].id;
  }
  return n;
}

/* Mean distance of a detection's corners to the truth's, whatever order either lists them in. */
static double corner_error(const double (*found)[2], const double (*truth)[2]) {
  double sum = 0;
  for (int k = 0; k < 4; k++) {
    double best = INFINITY;
    for (int j = 0; j < 4; j++) best = fmin(best, hypot(found[k][0] - truth[j][0], found[k][1] - truth[j][1]));
    sum += best / 4;
  }
  return sum;
}

/* Scores one frame's detections (ids and corners) against the visible tags. */
static void score(peer_result *r, const int *ids, double (*corners)[4][2], int n, const int *vis, double (*truth)[4][2],
                  int n_vis) {
  r->visible += n_vis;
  for (int v = 0; v < n_vis; v++)
    for (int i = 0; i < n; i++)
      if (ids[i] == vis[v]) {
        r->found++, r->corner_px += corner_error((const double(*)[2])corners[i], (const double(*)[2])truth[v]);
        break;
      }
}

/* Ours (decimate, or 0 for the peer with refine method) on every frame. */
static void run_detector(const frame_data *f, const ar_board *board, const ar_camera *cam, double decimate, int refine,
                         peer_result *r) {
  memset(r, 0, sizeof *r);
  ar_detector *d = NULL;
  ar_detector_desc desc = {.decimate = decimate};
  if (decimate > 0 && ar_detector_create(&d, &desc)) return;
  static int ids[AR_BOARD_MAX_TAGS], vis[AR_BOARD_MAX_TAGS];
  static double corners[AR_BOARD_MAX_TAGS][4][2], truth[AR_BOARD_MAX_TAGS][4][2];
  for (int k = 0; k < FRAMES; k++) {
    int n = 0;
    int64_t t0 = ar_now_ns();
    if (d) {
      static ar_detection det[AR_BOARD_MAX_TAGS];
      ar_detect(d, &f[k].gray, det, AR_BOARD_MAX_TAGS, &n);
      for (int i = 0; i < n && i < AR_BOARD_MAX_TAGS; i++) ids[i] = det[i].id, memcpy(corners[i], det[i].corners, sizeof corners[i]);
    } else {
      static ar_cv_marker m[AR_BOARD_MAX_TAGS];
      ar_cv_aruco_detect(&f[k].gray, refine, m, AR_BOARD_MAX_TAGS, &n);
      for (int i = 0; i < n && i < AR_BOARD_MAX_TAGS; i++) ids[i] = m[i].id, memcpy(corners[i], m[i].corners, sizeof corners[i]);
    }
    r->ms += (double)(ar_now_ns() - t0) * 1e-6 / FRAMES;
    int n_vis = visible_tags(board, cam, &f[k].truth, vis, truth);
    score(r, ids, corners, n < AR_BOARD_MAX_TAGS ? n : AR_BOARD_MAX_TAGS, vis, truth, n_vis);
  }
  if (r->found) r->corner_px /= r->found;
  r->recall = r->visible ? (double)r->found / r->visible : 0;
  ar_detector_destroy(d);
}

static void peer_row(bench_out *b, int w, int h, const char *who, const peer_result *r) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "table", "peer");
  cJSON_AddNumberToObject(o, "width_px", w);
  cJSON_AddNumberToObject(o, "height_px", h);
  cJSON_AddStringToObject(o, "detector", who);
  cJSON_AddNumberToObject(o, "recall", r->recall);
  cJSON_AddNumberToObject(o, "corner_error_px", r->corner_px);
  cJSON_AddNumberToObject(o, "ms", r->ms);
  char text[200];
  snprintf(text, sizeof text, "%4dx%-4d %-34s recall %5.1f %% (%ld/%ld), corner error %.3f px, %.2f ms", w, h, who,
           100 * r->recall, r->found, r->visible, r->corner_px, r->ms);
  bench_row(b, o, text);
}

/* Ours at decimate 1 and 2 against ArUco without refinement, with sub-pixel corners and with its
 * AprilTag-2 quads, on the same frames in this process. */
static void compare_with_peer(bench_out *b, const frame_data *f, const ar_board *board, const ar_camera *cam, int w,
                              int h) {
  static const char *const names[3] = {"OpenCV ArUco (36h11), no refinement", "OpenCV ArUco (36h11), sub-pixel",
                                        "OpenCV ArUco (36h11), AprilTag quads"};
  peer_result r;
  for (int dec = 1; dec <= 2; dec++) {
    run_detector(f, board, cam, dec, 0, &r);
    peer_row(b, w, h, dec == 1 ? "arlux (libapriltag), decimate 1" : "arlux (libapriltag), decimate 2", &r);
  }
  for (int refine = 0; refine < 3; refine++) {
    run_detector(f, board, cam, 0, refine, &r);
    peer_row(b, w, h, names[refine], &r);
  }
}

/* >>the drawn pose's lag against its shake ------------------------------------------------------ */

#define LAG_FRAMES 90 /* the handheld preset's first cycle: still 1 s, a quick turn and back, a quick shift and back */

typedef struct lag_input {
  ar_board_pose measured[LAG_FRAMES];
  ar_pose truth[LAG_FRAMES];
  ar_board board;
  ar_camera cam;
} lag_input;

static int compare_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Each frame of the handheld session detected and posed once (decimate 1). */
static int lag_measure(lag_input *in, double motion_blur, char *dir, size_t size) {
  snprintf(dir, size, "%s/arlux-bench-lag-XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
  if (!mkdtemp(dir)) return dir[0] = 0, 1;
  char session[600], path[700];
  snprintf(session, sizeof session, "%s/s", dir);
  ar_synth_options opt = {.out_dir = session, .preset = "handheld", .frames = LAG_FRAMES, .seed = 5, .probe_latency = -1,
                          .motion_blur = motion_blur};
  ar_pose_file truth;
  int rc = ar_synth_run(&opt, NULL, NULL);
  snprintf(path, sizeof path, "%s/board.yaml", session);
  if (!rc) rc = ar_board_load(path, &in->board);
  snprintf(path, sizeof path, "%s/calib/scene.yaml", session);
  if (!rc) rc = ar_cv_read_camera(path, &in->cam);
  snprintf(path, sizeof path, "%s/truth/scene_poses.csv", session);
  if (!rc) rc = ar_pose_file_read(path, &truth);
  if (rc) return 1;
  ar_detector *d;
  ar_detector_desc desc = {.decimate = 1};
  rc = ar_detector_create(&d, &desc);
  static ar_detection det[AR_BOARD_MAX_TAGS];
  for (int k = 0; k < LAG_FRAMES && !rc; k++) {
    const ar_pose *T = ar_pose_file_find(&truth, (uint64_t)k);
    uint8_t *bytes = NULL;
    size_t n_bytes;
    bool degraded;
    ar_image gray = {0};
    int n = 0;
    snprintf(path, sizeof path, "%s/scene/%06d.jpg", session, k);
    rc = !T || ar_input_read(path, 0, &bytes, &n_bytes) || ar_jpeg_decode(bytes, n_bytes, AR_PIX_GRAY8, &gray, &degraded);
    if (!rc) in->truth[k] = *T, rc = ar_detect(d, &gray, det, AR_BOARD_MAX_TAGS, &n);
    if (!rc) ar_board_estimate_pose(&in->board, &in->cam, det, n, 0, &in->measured[k]);
    free(bytes), ar_image_free(&gray);
  }
  ar_detector_destroy(d);
  ar_pose_file_free(&truth);
  return rc != 0;
}

/* The filter over the measurements: the drawn points' distance from the truth's on moving frames
 * (median, p95, max px) and their RMS frame-to-frame shake while still (frames 10..29), time. */
static void lag_row(bench_out *b, const lag_input *in, double motion_blur, enum ar_pose_filter filter, double lag_px) {
  ar_pose_tracker t;
  ar_pose_tracker_init(&t, &in->cam, &in->board, filter);
  t.lag_px = lag_px;
  double moving[LAG_FRAMES], shake = 0;
  int n_moving = 0, n_still = 0;
  ar_pose prev = in->truth[0];
  int64_t t0 = ar_now_ns();
  for (int k = 0; k < LAG_FRAMES; k++) {
    ar_tracked_pose tp;
    ar_pose_track(&t, &in->measured[k], k * 33333333LL, &tp);
    if (!tp.valid) continue;
    if (k >= 30) moving[n_moving++] = ar_pose_tracker_image_distance(&t, &tp.filtered, &in->truth[k]);
    else if (k >= 10) {
      double step = ar_pose_tracker_image_distance(&t, &tp.filtered, &prev);
      shake += step * step, n_still++;
    }
    prev = tp.filtered;
  }
  double us = (double)(ar_now_ns() - t0) * 1e-3 / LAG_FRAMES;
  if (!n_moving || !n_still) return;
  qsort(moving, (size_t)n_moving, sizeof *moving, compare_double);
  double median = moving[n_moving / 2], p95 = moving[(int)(0.95 * (n_moving - 1))], worst = moving[n_moving - 1];
  shake = sqrt(shake / n_still);
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "table", "lag");
  cJSON_AddStringToObject(o, "filter", ar_pose_filter_name(filter));
  cJSON_AddNumberToObject(o, "motion_blur", motion_blur);
  if (filter != AR_POSE_FILTER_NONE) cJSON_AddNumberToObject(o, "lag_bound_px", lag_px);
  cJSON_AddNumberToObject(o, "lag_median_px", median);
  cJSON_AddNumberToObject(o, "lag_p95_px", p95);
  cJSON_AddNumberToObject(o, "lag_max_px", worst);
  cJSON_AddNumberToObject(o, "still_shake_px", shake);
  cJSON_AddNumberToObject(o, "filter_us", us);
  char text[240], name[48];
  snprintf(name, sizeof name, filter == AR_POSE_FILTER_NONE ? "none (each frame's own)" : "adaptive, lag_px %.2f", lag_px);
  snprintf(text, sizeof text, "%s%-24s moving: %.3f px median, %.3f p95, %.3f max from the truth; still: shake %.4f px; %.2f us",
           motion_blur > 0 ? "blurred: " : "sharp:   ", name, median, p95, worst, shake, us);
  bench_row(b, o, text);
}

/* The handheld preset (seed 5): what each filter setting leaves behind when the camera jerks, against
 * what it lets through when the camera is still; sharp, and (not --quick) with the shutter open half
 * of each frame (motion blur). */
static void lag_table(bench_out *b, bool quick) {
  for (int blurred = 0; blurred <= (quick ? 0 : 1); blurred++) {
    double blur = blurred ? 0.5 : 0;
    lag_input *in = calloc(1, sizeof *in);
    char dir[600] = "";
    if (in && !lag_measure(in, blur, dir, sizeof dir)) {
      lag_row(b, in, blur, AR_POSE_FILTER_NONE, 0);
      static const double bounds[] = {1.0, 0.3, 0.1};
      for (int i = 0; i < 3; i++) lag_row(b, in, blur, AR_POSE_FILTER_ADAPTIVE, bounds[i]);
    }
    if (dir[0]) nftw(dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS);
    free(in);
  }
}

int ar_bench_track(bool quick, bool json) {
  bench_out b;
  bench_begin(&b, "track", json);
  frame_data *f = calloc(FRAMES, sizeof *f);
  if (!f) return 1;
  static const int sizes[3][2] = {{640, 480}, {1280, 720}, {1920, 1080}};
  static const double decimations[] = {1, 1.5, 2, 3, 4};
  char dir[512];
  ar_board board;
  ar_camera cam;
  for (int s = 0; s < (quick ? 1 : 3); s++) { /* quick: 640x480 alone, no jitter table */
    if (synth_frames("orbit", sizes[s][0], sizes[s][1], 0, f, &board, &cam, dir, sizeof dir)) continue;
    run_result r;
    for (size_t di = 0; di < sizeof decimations / sizeof decimations[0]; di++) {
      run(f, &board, &cam, decimations[di], false, &r);
      row(&b, "decimation", sizes[s][0], sizes[s][1], decimations[di], false, 0, &r);
    }
    for (int dec = 1; dec <= 2; dec++) {
      run(f, &board, &cam, dec, true, &r);
      row(&b, "window", sizes[s][0], sizes[s][1], dec, true, 0, &r);
    }
    compare_with_peer(&b, f, &board, &cam, sizes[s][0], sizes[s][1]);
    free_frames(f, dir);
  }
  static const double distances[] = {0.5, 1, 2};
  for (int k = 0; k < (quick ? 0 : 3); k++) {
    if (synth_frames("static", 640, 480, distances[k], f, &board, &cam, dir, sizeof dir)) continue;
    run_result r;
    run(f, &board, &cam, 1, false, &r);
    row(&b, "jitter", 640, 480, 1, false, distances[k], &r);
    free_frames(f, dir);
  }
  lag_table(&b, quick);
  free(f);
  return bench_end(&b);
}
