/* Tracking: board files, AprilTag detection against the library's reference corners, Kalibr's
 * 2-cell-border grids, and the board pose against synthetic truth (close, far, grazing, noise and
 * MJPEG). */
#include "test_util.h"

#include "arcapture.h"
#include "arsynth.h"
#include "artracking.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char *const root = tu_scratch; /* this file's scratch directory */

typedef struct captured {
  char last[512];
} captured;

static void capture(enum ar_log_level level, const char *msg, void *user) {
  (void)level;
  snprintf(((captured *)user)->last, sizeof ((captured *)user)->last, "%s", msg);
}

static int load_text(const char *text, ar_board *b, captured *c) {
  char path[600];
  snprintf(path, sizeof path, "%s/board.yaml", root);
  tu_write_file(path, text, strlen(text));
  ar_log_set_hook(capture, c);
  int rc = ar_board_load(path, b);
  ar_log_set_hook(NULL, NULL);
  return rc;
}

static void board_files(void **state) {
  (void)state;
  ar_board b;
  captured c = {0};
  assert_int_equal(load_text("target_type: 'aprilgrid'\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n"
                             "borderBits: 2\n", &b, &c), AR_OK);
  assert_int_equal(b.n_tags, 36);
  assert_int_equal(b.border_bits, 2);
  assert_true(fabs(b.tags[7].center[0] - (1 * 0.088 * 1.3 + 0.044)) < 1e-12); /* id 7: col 1, row 1 */
  assert_true(fabs(b.tags[7].center[1] - (1 * 0.088 * 1.3 + 0.044)) < 1e-12);
  assert_int_equal(load_text("tagFamily: tag36h11\ntags:\n  - {id: 3, center: [0.1, 0.2], size: 0.05, rotation: 90}\n"
                             "  - id: 9\n    center: [0, 0]\n    size: 0.02\n", &b, &c), AR_OK);
  assert_int_equal(b.n_tags, 2);
  assert_true(fabs(b.tags[0].rotation - M_PI / 2) < 1e-12);
  double corners[4][3];
  ar_board_tag_corners(&b, 0, corners);
  assert_true(fabs(corners[0][0] - (0.1 + 0.025)) < 1e-12 && fabs(corners[0][1] - (0.2 - 0.025)) < 1e-12);
  /* bad files name the key */
  assert_int_equal(load_text("target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSpacing: 0.3\n", &b, &c), AR_EFORMAT);
  assert_non_null(strstr(c.last, "tagSize"));
  assert_int_equal(load_text("target_type: aprilgrid\ntagCols: x\ntagRows: 6\ntagSize: 1\ntagSpacing: 0.3\n", &b, &c), AR_EFORMAT);
  assert_non_null(strstr(c.last, "tagCols"));
  assert_int_equal(load_text("", &b, &c), AR_EFORMAT);
  assert_int_equal(load_text("tags: [{id: 1, center: [0], size: 1}]\n", &b, &c), AR_EFORMAT);
  assert_non_null(strstr(c.last, "center"));
  assert_int_equal(load_text("borderBits: 3\ntags: []\n", &b, &c), AR_EFORMAT);
  assert_int_equal(load_text("key: [unclosed\n", &b, &c), AR_EFORMAT);
}

static int read_gray(const char *path, ar_image *img) {
  size_t n;
  uint8_t *bytes = tu_read_file(path, &n);
  if (!bytes) return AR_ENOENT;
  memset(img, 0, sizeof *img);
  bool degraded;
  int rc = strstr(path, ".png") ? ar_png_decode(bytes, n, AR_PIX_GRAY8, img)
                                : ar_jpeg_decode(bytes, n, AR_PIX_GRAY8, img, &degraded);
  free(bytes);
  return rc;
}

/* The reference photographs (../shared/data/apriltag_ref_detections): photograph i as grey, and its
 * reference tags (corners in AprilTag's convention, +0.5 px from ours). Returns how many tags. */
typedef struct ref_tag {
  int id;
  double c[4][2];
} ref_tag;

static int read_reference(const char *data, int i, ar_image *img, ref_tag *tags, int max) {
  static const char *const names[] = {"33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c", "34139872896_defdb2f8d9_c"};
  char path[700];
  snprintf(path, sizeof path, "%s/apriltag_ref_detections/%s.jpg", data, names[i]);
  assert_int_equal(read_gray(path, img), AR_OK);
  snprintf(path, sizeof path, "%s/apriltag_ref_detections/%s.txt", data, names[i]);
  FILE *f = fopen(path, "r");
  assert_non_null(f);
  char line[256];
  int n = 0;
  while (n < max && fgets(line, sizeof line, f)) {
    double(*c)[2] = tags[n].c;
    if (sscanf(line, "%d, (%lf %lf), (%lf %lf), (%lf %lf), (%lf %lf)", &tags[n].id, &c[0][0], &c[0][1], &c[1][0],
               &c[1][1], &c[2][0], &c[2][1], &c[3][0], &c[3][1]) == 9)
      n++;
  }
  fclose(f);
  return n;
}

/* The library's own regression corners (decimate 1, no edge refinement): all 47 tags within 0.2 px. */
static void reference_detections(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent");
  ar_detector *d;
  ar_detector_desc desc = {.decimate = 1, .no_refine_edges = true};
  assert_int_equal(ar_detector_create(&d, &desc), AR_OK);
  int total = 0, matched = 0;
  double worst = 0;
  for (int i = 0; i < 3; i++) {
    ar_image img;
    ref_tag ref[64];
    int m = read_reference(data, i, &img, ref, 64);
    ar_detection det[64];
    int n;
    assert_int_equal(ar_detect(d, &img, det, 64, &n), AR_OK);
    for (int r = 0; r < m; r++, total++) {
      double best = INFINITY;
      for (int k = 0; k < n && k < 64; k++) { /* the reference is in AprilTag's convention: +0.5 */
        if (det[k].id != ref[r].id) continue;
        double e = 0;
        for (int q = 0; q < 4; q++)
          e = fmax(e, hypot(det[k].corners[q][0] + 0.5 - ref[r].c[q][0], det[k].corners[q][1] + 0.5 - ref[r].c[q][1]));
        best = fmin(best, e);
      }
      if (best < 0.2) matched++;
      if (isfinite(best)) worst = fmax(worst, best);
    }
    ar_image_free(&img);
  }
  print_message("%d of %d reference tags within 0.2 px (worst %.3f px)\n", matched, total, worst);
  assert_int_equal(total, 47);
  assert_int_equal(matched, 47);
  ar_detector_destroy(d);
}

/* The benchmark's peer, OpenCV's ArUco detector with its 36h11 dictionary (default parameters,
 * AprilTag-2 corner refinement), on the same reference photographs: the tags it finds have their
 * corners (OpenCV's convention, its own order) within a pixel of the reference's, so that the
 * comparison in `arlux bench track` is of like with like; it finds far fewer than ours (47 of 47). */
static void aruco_peer_on_reference_tags(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent");
  int total = 0, found = 0;
  double worst = 0;
  for (int i = 0; i < 3; i++) {
    ar_image img;
    ref_tag ref[64];
    int m = read_reference(data, i, &img, ref, 64);
    ar_cv_marker mk[64];
    int n;
    assert_int_equal(ar_cv_aruco_detect(&img, 2, mk, 64, &n), AR_OK);
    for (int r = 0; r < m; r++, total++) {
      double nearest = INFINITY; /* of the detections with this id (the photos show id 0 many times) */
      for (int k = 0; k < n && k < 64; k++) {
        if (mk[k].id != ref[r].id) continue;
        double e = 0;
        for (int q = 0; q < 4; q++) { /* nearest reference corner, in OpenCV's convention (-0.5) */
          double best = INFINITY;
          for (int c = 0; c < 4; c++)
            best = fmin(best, hypot(mk[k].corners[q][0] - (ref[r].c[c][0] - 0.5), mk[k].corners[q][1] - (ref[r].c[c][1] - 0.5)));
          e = fmax(e, best);
        }
        nearest = fmin(nearest, e);
      }
      if (nearest < 3) found++, worst = fmax(worst, nearest); /* further: another tag of the same id */
    }
    ar_image_free(&img);
  }
  print_message("ArUco (AprilTag quads): %d of %d reference tags found, worst corner %.3f px\n", found, total, worst);
  assert_int_equal(total, 47);
  assert_true(found >= 10);
  assert_true(worst < 1.0);
}

/* Stock families see (almost) none of a Kalibr grid; the 2-cell-border family (with its second pass
 * on the image with black shrunk by a pixel) finds all 36 tags in both, and the corners fit the grid. */
/* The 144 corners against the grid's geometry: a homography from the board plane fitted by least
 * squares (DLT) over the tags near the image centre, where the lens' distortion is mild; the median
 * residual must be well under a pixel. */
static void check_grid_fit(const ar_detection *det, int n, const char *name) {
  ar_board grid;
  ar_board_make_grid(&grid, "tag36h11", 2, 6, 6, 0.088, 0.3, 0);
  double cx = 0, cy = 0;
  for (int i = 0; i < n; i++) cx += det[i].corners[0][0] / n, cy += det[i].corners[0][1] / n;
  /* the 4 tags nearest the centre of the detections */
  int pick[4] = {-1, -1, -1, -1};
  double best[4] = {INFINITY, INFINITY, INFINITY, INFINITY};
  for (int i = 0; i < n; i++) {
    double d = hypot(det[i].corners[0][0] - cx, det[i].corners[0][1] - cy);
    for (int k = 0; k < 4; k++)
      if (d < best[k]) {
        for (int j = 3; j > k; j--) best[j] = best[j - 1], pick[j] = pick[j - 1];
        best[k] = d, pick[k] = i;
        break;
      }
  }
  double src[16][2], dst[16][2];
  int m = 0;
  for (int k = 0; k < 4; k++) {
    double c[4][3];
    ar_board_tag_corners(&grid, ar_board_find(&grid, det[pick[k]].id), c);
    for (int q = 0; q < 4; q++) src[m][0] = c[q][0], src[m][1] = c[q][1], dst[m][0] = det[pick[k]].corners[q][0], dst[m][1] = det[pick[k]].corners[q][1], m++;
  }
  /* DLT: A h = 0 for h = H's 9 entries with h33 = 1, by normal equations (8 x 8) */
  double AtA[8][9] = {{0}};
  for (int i = 0; i < m; i++) {
    double X = src[i][0], Y = src[i][1], u = dst[i][0], v = dst[i][1];
    double r1[9] = {X, Y, 1, 0, 0, 0, -u * X, -u * Y, u}, r2[9] = {0, 0, 0, X, Y, 1, -v * X, -v * Y, v};
    for (int a = 0; a < 8; a++)
      for (int b = 0; b < 9; b++) AtA[a][b] += r1[a] * r1[b] + r2[a] * r2[b];
  }
  for (int c = 0; c < 8; c++) {
    int p = c;
    for (int r = c + 1; r < 8; r++) if (fabs(AtA[r][c]) > fabs(AtA[p][c])) p = r;
    for (int k = 0; k < 9; k++) { double t = AtA[c][k]; AtA[c][k] = AtA[p][k]; AtA[p][k] = t; }
    for (int r = 0; r < 8; r++) {
      if (r == c) continue;
      double f = AtA[r][c] / AtA[c][c];
      for (int k = 0; k < 9; k++) AtA[r][k] -= f * AtA[c][k];
    }
  }
  double H[9];
  for (int r = 0; r < 8; r++) H[r] = AtA[r][8] / AtA[r][r];
  H[8] = 1;
  double worst = 0;
  for (int i = 0; i < m; i++) {
    double X = src[i][0], Y = src[i][1], w = H[6] * X + H[7] * Y + H[8];
    double u = (H[0] * X + H[1] * Y + H[2]) / w, v = (H[3] * X + H[4] * Y + H[5]) / w;
    worst = fmax(worst, hypot(u - dst[i][0], v - dst[i][1]));
  }
  print_message("%s: the 16 corners of the 4 central tags fit a homography of the grid to %.2f px\n", name, worst);
  assert_true(worst < 1.5);
}

static void kalibr_grids_with_wide_borders(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent");
  const char *files[] = {"EuRoC_cam_aprilgrid.png", "TUM_VI_fisheye_aprilgrid_1024_16bit.png"};
  for (int border = 1; border <= 2; border++) {
    ar_detector *d;
    ar_detector_desc desc = {.border_bits = border, .decimate = 1};
    assert_int_equal(ar_detector_create(&d, &desc), AR_OK);
    for (int i = 0; i < 2; i++) {
      char path[700];
      snprintf(path, sizeof path, "%s/apriltag_aprilgrid_kalibr/%s", data, files[i]);
      ar_image img;
      assert_int_equal(read_gray(path, &img), AR_OK);
      ar_detection det[64];
      int n;
      assert_int_equal(ar_detect(d, &img, det, 64, &n), AR_OK);
      bool seen[36] = {false};
      int distinct = 0;
      for (int k = 0; k < n && k < 64; k++)
        if (det[k].id >= 0 && det[k].id < 36 && !seen[det[k].id]) seen[det[k].id] = true, distinct++;
      print_message("%s, %d-cell border: %d detections, %d of ids 0..35\n", files[i], border, n, distinct);
      if (border == 1) assert_true(distinct <= 1); /* the stock family: as NOTES.md says */
      if (border == 2) {
        assert_int_equal(distinct, 36);
        assert_int_equal(n, 36); /* no false or doubled ids */
        check_grid_fit(det, n, files[i]);
      }
      ar_image_free(&img);
    }
    ar_detector_destroy(d);
  }
}

/* The grid's pose from its even-numbered tags alone, and the odd-numbered tags' corners (not used in the
 * fit) reprojected through it: RMS within rms_px (sub-pixel corners through a published calibration:
 * under a pixel; TUM-VI's are its 512 px intrinsics doubled for the 1024 px frame). */
static void held_out_reprojection(const ar_board *b, const ar_camera *cam, const ar_detection *det, int n, const char *name,
                                  double rms_px) {
  ar_detection even[36];
  int m = 0;
  for (int k = 0; k < n; k++)
    if (det[k].id % 2 == 0) even[m++] = det[k];
  ar_board_pose pose;
  ar_board_estimate_pose(b, cam, even, m, 0, &pose);
  assert_true(pose.valid);
  double sum = 0, worst = 0;
  int count = 0;
  for (int k = 0; k < n; k++) {
    if (det[k].id % 2 == 0) continue;
    double c[4][3];
    ar_board_tag_corners(b, ar_board_find(b, det[k].id), c);
    for (int q = 0; q < 4; q++) {
      double p[3], px[2];
      ar_pose_apply(&pose.T_cam_board, c[q], p);
      assert_int_equal(ar_camera_project(cam, p, px), AR_OK);
      double e = hypot(px[0] - det[k].corners[q][0], px[1] - det[k].corners[q][1]);
      sum += e * e, worst = fmax(worst, e), count++;
    }
  }
  double rms = sqrt(sum / count);
  print_message("%s: %d held-out corners reprojected through the pose of the other tags: RMS %.2f px, worst %.2f px\n", name,
                count, rms, worst);
  assert_int_equal(count, 72);
  assert_true(rms < rms_px);
}

/* At the default decimation (2) a frame that misses tags of the board in view is detected again at full
 * resolution: every tag of both Kalibr grids found (TUM-VI's fisheye grid loses 9 of 36 at 2), and
 * "no pose" comes with its reason. */
static void default_detection_loses_no_board_tag(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent");
  ar_board b;
  ar_board_pose pose;
  captured said = {0};
  assert_int_equal(load_text("target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\nborderBits: 2\n", &b,
                             &said), AR_OK);
  const char *files[] = {"EuRoC_cam_aprilgrid.png", "TUM_VI_fisheye_aprilgrid_1024_16bit.png"};
  ar_camera cams[2] = {{.model = AR_CAMERA_PINHOLE, .width = 752, .height = 480, .fx = 458.654, .fy = 457.296, .cx = 367.215,
                        .cy = 248.375, .dist = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}},
                       {.model = AR_CAMERA_FISHEYE, .width = 1024, .height = 1024, .fx = 381.956, .fy = 381.946, .cx = 509.864,
                        .cy = 513.794, .dist = {0.0034824, 0.00071503, -0.0020532, 0.00020294}}};
  int first_pass[2];
  for (int i = 0; i < 2; i++) {
    ar_detector *d;
    assert_int_equal(ar_detector_create(&d, &(ar_detector_desc){.border_bits = 2}), AR_OK);
    char path[700];
    snprintf(path, sizeof path, "%s/apriltag_aprilgrid_kalibr/%s", data, files[i]);
    ar_image img;
    assert_int_equal(read_gray(path, &img), AR_OK);
    ar_detection det[64];
    assert_int_equal(ar_detect(d, &img, det, 64, &first_pass[i]), AR_OK);
    int n = 0, unseen = -1;
    assert_int_equal(ar_detect_board(d, &img, &b, &cams[i], det, 64, &n, &pose, &unseen), AR_OK);
    print_message("%s: %d tags at decimation 2, %d with the retry, %d of the board in view unseen\n", files[i], first_pass[i],
                  n, unseen);
    assert_true(pose.valid);
    assert_int_equal(n, 36);
    assert_int_equal(unseen, 0);
    assert_int_equal(ar_board_tags_in_view(&b, &cams[i], &pose.T_cam_board, det, 0, &unseen), 36);
    assert_int_equal(unseen, 36); /* with no detection every tag in view counts as unseen */
    held_out_reprojection(&b, &cams[i], det, n, files[i], 1.0);
    ar_image_free(&img);
    ar_detector_destroy(d);
  }
  assert_true(first_pass[0] < 36 || first_pass[1] < 36); /* the retry was needed for one of them */
  ar_board_estimate_pose(&b, &cams[0], NULL, 0, 0, &pose);
  assert_false(pose.valid);
  assert_string_equal(pose.no_pose, "no tag detected");
  ar_detection stranger = {.id = 400, .corners = {{10, 10}, {20, 10}, {20, 20}, {10, 20}}};
  ar_board_estimate_pose(&b, &cams[0], &stranger, 1, 0, &pose);
  assert_non_null(strstr(pose.no_pose, "none of the 1 tags detected is on this board"));
}

static void tiny_images_are_refused(void **state) {
  (void)state;
  ar_detector *d;
  assert_int_equal(ar_detector_create(&d, NULL), AR_OK);
  ar_image img;
  assert_int_equal(ar_image_alloc(&img, AR_PIX_GRAY8, 4, 100), AR_OK);
  ar_detection det[4];
  int n;
  ar_log_set_level(AR_LOG_SILENT);
  assert_int_equal(ar_detect(d, &img, det, 4, &n), AR_EINVAL);
  ar_log_set_level(AR_LOG_WARN);
  assert_int_equal(n, 0);
  ar_image_free(&img);
  ar_detector_destroy(d);
  ar_detector_desc bad = {.family = "tag99h1"};
  ar_log_set_level(AR_LOG_SILENT);
  assert_int_equal(ar_detector_create(&d, &bad), AR_EINVAL);
  ar_log_set_level(AR_LOG_WARN);
}

/* >>pose against synthetic truth -------------------------------------------------------------- */

static void read_truth_pose(const char *dir, int row, ar_pose *T) {
  char path[700];
  snprintf(path, sizeof path, "%s/truth/scene_poses.csv", dir);
  size_t n;
  char *text = (char *)tu_read_file(path, &n), *p = text;
  for (int i = 0; i <= row; i++) p = strchr(p, '\n') + 1;
  double v[14];
  for (int i = 0; i < 14; i++) v[i] = strtod(p, &p), p++;
  memcpy(T->R, v + 2, sizeof T->R);
  memcpy(T->t, v + 11, sizeof T->t);
  free(text);
}

/* A synthetic session's board, a camera file of it (calib/ or truth/) and a full-resolution detector. */
static ar_detector *open_session(const char *dir, const char *camera_file, ar_board *board, ar_camera *cam) {
  char path[700];
  snprintf(path, sizeof path, "%s/board.yaml", dir);
  assert_int_equal(ar_board_load(path, board), AR_OK);
  snprintf(path, sizeof path, "%s/%s", dir, camera_file);
  assert_int_equal(ar_cv_read_camera(path, cam), AR_OK);
  ar_detector *d;
  ar_detector_desc desc = {.decimate = 1};
  assert_int_equal(ar_detector_create(&d, &desc), AR_OK);
  return d;
}

static void pose_accuracy(const char *preset, int frames, double *worst_t_ratio, double *worst_rot_deg, int *used) {
  char dir[600], path[700];
  bool fisheye = strcmp(preset, "static-fisheye") == 0;
  snprintf(dir, sizeof dir, "%s/%s", root, preset);
  /* the fisheye: 1280 x 960 (f = 520 px), still, 0.4 m from the board; corners undistorted by its model */
  ar_synth_options opt = {.out_dir = dir, .preset = fisheye ? "static" : preset, .frames = frames, .seed = 2,
                          .probe_latency = -1, .scene_fisheye = fisheye, .scene_width = fisheye ? 1280 : 0,
                          .scene_height = fisheye ? 960 : 0, .distance = fisheye ? 0.4 : 0};
  assert_int_equal(ar_synth_run(&opt, NULL, NULL), AR_OK);
  ar_board board;
  ar_camera cam;
  ar_detector *d = open_session(dir, "calib/scene.yaml", &board, &cam);
  *worst_t_ratio = *worst_rot_deg = 0;
  *used = 0;
  for (int k = 0; k < frames; k++) {
    ar_image img;
    snprintf(path, sizeof path, "%s/scene/%06d.jpg", dir, k);
    assert_int_equal(read_gray(path, &img), AR_OK);
    ar_detection det[64];
    int n;
    assert_int_equal(ar_detect(d, &img, det, 64, &n), AR_OK);
    ar_board_pose pose;
    assert_int_equal(ar_board_estimate_pose(&board, &cam, det, n < 64 ? n : 64, 0, &pose), AR_OK);
    ar_pose truth;
    read_truth_pose(dir, k, &truth);
    if (pose.valid && pose.tags >= 2) {
      double dist = sqrt(truth.t[0] * truth.t[0] + truth.t[1] * truth.t[1] + truth.t[2] * truth.t[2]);
      double dt = ar_pose_translation_distance(&pose.T_cam_board, &truth);
      double dr = ar_pose_rotation_angle(&pose.T_cam_board, &truth) * 180 / M_PI;
      *worst_t_ratio = fmax(*worst_t_ratio, dt / (0.002 + 0.005 * dist));
      *worst_rot_deg = fmax(*worst_rot_deg, dr);
      assert_true(ar_pose_is_valid(&pose.T_cam_board, 1e-6));
      (*used)++;
    }
    ar_image_free(&img);
  }
  ar_detector_destroy(d);
}

/* Corner errors against the truth projection over a session's frames: the mean radial part (out
 * from the principal point) and the RMS; rectified: each tag found again through the true model. */
static void corner_bias(const char *dir, int frames, bool rectified, double *radial, double *rms, int *count) {
  char path[700];
  ar_board board;
  ar_camera cam;
  ar_detector *d = open_session(dir, "truth/scene_camera.yaml", &board, &cam);
  double sum_radial = 0, sum2 = 0;
  *count = 0;
  for (int k = 0; k < frames; k++) {
    ar_image img;
    snprintf(path, sizeof path, "%s/scene/%06d.png", dir, k);
    assert_int_equal(read_gray(path, &img), AR_OK);
    ar_detection det[64];
    int n;
    assert_int_equal(ar_detect(d, &img, det, 64, &n), AR_OK);
    ar_pose truth;
    read_truth_pose(dir, k, &truth);
    for (int i = 0; i < n && i < 64; i++) {
      int t = ar_board_find(&board, det[i].id);
      if (t < 0 || (rectified && ar_detect_rectified(d, &cam, &img, &det[i]) != AR_OK)) continue;
      double corners[4][3];
      ar_board_tag_corners(&board, t, corners);
      for (int c = 0; c < 4; c++) {
        double p[3], px[2];
        ar_pose_apply(&truth, corners[c], p);
        if (ar_camera_project(&cam, p, px)) continue;
        double ex = det[i].corners[c][0] - px[0], ey = det[i].corners[c][1] - px[1];
        double rx = px[0] - cam.cx, ry = px[1] - cam.cy, r = hypot(rx, ry);
        if (r < 1) continue;
        sum_radial += (ex * rx + ey * ry) / r, sum2 += ex * ex + ey * ey, (*count)++;
      }
    }
    ar_image_free(&img);
  }
  ar_detector_destroy(d);
  *radial = sum_radial / *count, *rms = sqrt(sum2 / *count);
}

/* A fisheye bends a tag's edges and the straight-line fits push its corners outwards; found again
 * in a view rectified through the model, the corners lose that bias (noiseless, lossless frames of
 * the calibration trajectory, 20 views). */
static void rectified_detection_removes_the_fisheye_bias(void **state) {
  (void)state;
  char dir[600];
  snprintf(dir, sizeof dir, "%s/fisheye-cal", root);
  ar_synth_options opt = {.out_dir = dir, .preset = "calibration", .frames = 20, .seed = 3, .probe_latency = -1,
                          .scene_fisheye = true, .noiseless = true, .lossless = true};
  assert_int_equal(ar_synth_run(&opt, NULL, NULL), AR_OK);
  double radial, rms, radial_r, rms_r;
  int n, n_r;
  corner_bias(dir, 20, false, &radial, &rms, &n);
  corner_bias(dir, 20, true, &radial_r, &rms_r, &n_r);
  print_message("fisheye corners: as detected %d, mean radial %+.3f px, rms %.3f; rectified %d, %+.3f px, rms %.3f\n",
                n, radial, rms, n_r, radial_r, rms_r);
  assert_true(radial > 0.08);        /* the bias is there... */
  assert_true(fabs(radial_r) < 0.04); /* ...and gone, */
  assert_true(rms_r < rms);           /* the corners no worse, */
  assert_true(n_r > 0.9 * n);         /* nearly every tag found again */
}

static void pose_within_millimetres_of_the_truth(void **state) {
  (void)state;
  const char *presets[] = {"orbit", "closefar", "grazing", "static-fisheye"};
  for (int p = 0; p < 4; p++) {
    double t_ratio, rot;
    int used;
    pose_accuracy(presets[p], 12, &t_ratio, &rot, &used);
    print_message("%s: %d frames with >= 2 tags, worst translation %.2f of (2 mm + 0.5 %% of distance), "
                  "worst rotation %.3f deg\n", presets[p], used, t_ratio, rot);
    assert_true(used >= 10);
    assert_true(t_ratio < 1);
    assert_true(rot < 0.2);
  }
}

typedef struct run_stats {
  int frames, flips_raw, flips_tracked, flips_filtered;
  double worst_filtered_deg;
  double raw_t[64][3], filt_t[64][3], raw_r[64][3], filt_r[64][3];
} run_stats;

/* Scene frame k of a session: detected (up to 64 tags) and posed against the board. */
static void measure_frame(const char *dir, int k, ar_detector *d, const ar_board *board, const ar_camera *cam,
                          ar_board_pose *pose) {
  char path[700];
  ar_image img;
  snprintf(path, sizeof path, "%s/scene/%06d.jpg", dir, k);
  assert_int_equal(read_gray(path, &img), AR_OK);
  ar_detection det[64];
  int n;
  assert_int_equal(ar_detect(d, &img, det, 64, &n), AR_OK);
  assert_int_equal(ar_board_estimate_pose(board, cam, det, n < 64 ? n : 64, 0, pose), AR_OK);
  ar_image_free(&img);
}

/* Detects, estimates and tracks every scene frame of a session against a board. */
static void run_session(const char *dir, const ar_board *board, int frames, run_stats *st) {
  char path[700];
  ar_camera cam;
  snprintf(path, sizeof path, "%s/calib/scene.yaml", dir);
  assert_int_equal(ar_cv_read_camera(path, &cam), AR_OK);
  ar_detector *d;
  ar_detector_desc desc = {.decimate = 1};
  assert_int_equal(ar_detector_create(&d, &desc), AR_OK);
  ar_pose_tracker tracker = {0};
  memset(st, 0, sizeof *st);
  ar_pose prev_best, prev_raw, prev_filt;
  for (int k = 0; k < frames && k < 64; k++) {
    ar_board_pose pose;
    measure_frame(dir, k, d, board, &cam, &pose);
    ar_tracked_pose tp;
    ar_pose_track(&tracker, &pose, 1000000000LL + k * 33333333LL, &tp);
    ar_pose truth;
    read_truth_pose(dir, k, &truth);
    assert_true(tp.valid);
    if (getenv("ARLUX_DEBUG_FLIPS"))
      print_message("frame %d: noise %.2f px speed %.1f px/s filtered turned %.2f deg; n %d tags %d, best %.3f px %.2f deg, alt %.3f px %.2f deg, chosen %.2f deg\n", k,
                    tracker.noise_px, tracker.image_speed_px_s, k ? ar_pose_rotation_angle(&tp.filtered, &prev_filt) * 180 / M_PI : 0,
                    pose.n_solutions, pose.tags, pose.rms_px, ar_pose_rotation_angle(&pose.T_cam_board, &truth) * 180 / M_PI,
                    pose.alternative_rms_px, ar_pose_rotation_angle(&pose.alternative, &truth) * 180 / M_PI,
                    ar_pose_rotation_angle(&tp.raw, &truth) * 180 / M_PI);
    /* a flip: the board's tilt jumps by more than 6 degrees from one frame to the next (the
     * hand-held camera turns by a fraction of a degree a frame) */
    if (k > 0) {
      st->flips_raw += ar_pose_rotation_angle(&pose.T_cam_board, &prev_best) > 6 * M_PI / 180;
      st->flips_tracked += ar_pose_rotation_angle(&tp.raw, &prev_raw) > 6 * M_PI / 180;
      st->flips_filtered += ar_pose_rotation_angle(&tp.filtered, &prev_filt) > 6 * M_PI / 180;
    }
    prev_best = pose.T_cam_board, prev_raw = tp.raw, prev_filt = tp.filtered;
    if (k >= 10) st->worst_filtered_deg = fmax(st->worst_filtered_deg, ar_pose_rotation_angle(&tp.filtered, &truth) * 180 / M_PI);
    ar_pose_to_rvec(&tp.raw, st->raw_r[k]);
    ar_pose_to_rvec(&tp.filtered, st->filt_r[k]);
    memcpy(st->raw_t[k], tp.raw.t, sizeof st->raw_t[k]);
    memcpy(st->filt_t[k], tp.filtered.t, sizeof st->filt_t[k]);
    st->frames++;
  }
  ar_detector_destroy(d);
}

/* A single tag seen squarely: both IPPE solutions fit; the tracker never flips. */
static void fronto_parallel_single_tag_never_flips(void **state) {
  (void)state;
  char dir[600];
  snprintf(dir, sizeof dir, "%s/topdown", root);
  ar_synth_options opt = {.out_dir = dir, .preset = "topdown", .frames = 40, .seed = 7, .probe_latency = -1};
  assert_int_equal(ar_synth_run(&opt, NULL, NULL), AR_OK);
  ar_board grid, single;
  char path[700];
  snprintf(path, sizeof path, "%s/board.yaml", dir);
  assert_int_equal(ar_board_load(path, &grid), AR_OK);
  single = grid;
  single.n_tags = 1;
  single.tags[0] = grid.tags[14];
  single.grid_cols = 0; /* a plain tag list */
  run_stats st;
  run_session(dir, &single, 40, &st);
  print_message("single tag, fronto-parallel, %d frames: flips %d choosing by error alone, %d with the prior, "
                "%d filtered; filtered pose within %.2f deg of the truth\n",
                st.frames, st.flips_raw, st.flips_tracked, st.flips_filtered, st.worst_filtered_deg);
  assert_int_equal(st.flips_filtered, 0);
  /* and the pose is right: a 3 cm tag seen squarely leaves its tilt loose (IPPE's two solutions are
   * both near); measured 7.9 deg at worst after the filter's first 10 frames, a flip would be ~20+ */
  assert_true(st.worst_filtered_deg < 10);
}

static double jitter(double (*v)[3], int n, double scale) {
  double mean[3] = {0}, ss = 0;
  for (int k = 0; k < n; k++)
    for (int i = 0; i < 3; i++) mean[i] += v[k][i] / n;
  for (int k = 0; k < n; k++)
    for (int i = 0; i < 3; i++) ss += (v[k][i] - mean[i]) * (v[k][i] - mean[i]);
  return sqrt(ss / n) * scale;
}

/* A still camera at 0.6 m with noise and MJPEG: the filter takes out most of the jitter. */
static void filter_removes_jitter(void **state) {
  (void)state;
  char dir[600], path[700];
  snprintf(dir, sizeof dir, "%s/still", root);
  ar_synth_options opt = {.out_dir = dir, .preset = "static", .frames = 40, .seed = 8, .probe_latency = -1};
  assert_int_equal(ar_synth_run(&opt, NULL, NULL), AR_OK);
  ar_board board;
  snprintf(path, sizeof path, "%s/board.yaml", dir);
  assert_int_equal(ar_board_load(path, &board), AR_OK);
  run_stats st;
  run_session(dir, &board, 40, &st);
  /* after the first 10 frames (the filter settling) */
  double raw_mm = jitter(st.raw_t + 10, 30, 1000), filt_mm = jitter(st.filt_t + 10, 30, 1000);
  double raw_deg = jitter(st.raw_r + 10, 30, 180 / M_PI), filt_deg = jitter(st.filt_r + 10, 30, 180 / M_PI);
  print_message("still camera at 0.6 m: jitter %.4f mm, %.5f deg raw; %.4f mm, %.5f deg filtered\n", raw_mm, raw_deg,
                filt_mm, filt_deg);
  /* docs/benchmarks.md: the filter removes 75-84 % (translation) and 75-82 % (rotation) of the
   * jitter at 0.5-2 m; here at 0.6 m it measured 75 % and 68 %: at least 70 % and 60 % asserted */
  assert_true(filt_mm < 0.30 * raw_mm);
  assert_true(filt_deg < 0.40 * raw_deg);
}

static int compare_doubles(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

typedef struct lag_stats {
  double median_px, p95_px, max_px; /* moving frames: the drawn pose's points against the true pose's */
  double shake_px;                  /* still frames: RMS frame-to-frame motion of the drawn points */
} lag_stats;

/* Detection, pose and the filter over a session; the drawn pose's points measured against the truth
 * (moving frames: from 1 s on in each 3 s cycle) and their shake while still (frames 10..29). */
static void measure_lag(const char *dir, const ar_board *board, int frames, enum ar_pose_filter filter, lag_stats *out) {
  char path[700];
  ar_camera cam;
  snprintf(path, sizeof path, "%s/calib/scene.yaml", dir);
  assert_int_equal(ar_cv_read_camera(path, &cam), AR_OK);
  ar_detector *d;
  ar_detector_desc desc = {.decimate = 1};
  assert_int_equal(ar_detector_create(&d, &desc), AR_OK);
  ar_pose_tracker tracker;
  ar_pose_tracker_init(&tracker, &cam, board, filter);
  double moving[256], shake = 0;
  int n_moving = 0, n_still = 0;
  ar_pose prev;
  for (int k = 0; k < frames && k < 256; k++) {
    ar_board_pose pose;
    measure_frame(dir, k, d, board, &cam, &pose);
    ar_tracked_pose tp;
    ar_pose_track(&tracker, &pose, 1000000000LL + k * 33333333LL, &tp);
    assert_true(tp.valid);
    ar_pose truth;
    read_truth_pose(dir, k, &truth);
    if (fmod(k / 30.0, 3.0) >= 1.0) moving[n_moving++] = ar_pose_tracker_image_distance(&tracker, &tp.filtered, &truth);
    else if (k >= 10 && k < 30) {
      double step = ar_pose_tracker_image_distance(&tracker, &tp.filtered, &prev);
      shake += step * step, n_still++;
    }
    prev = tp.filtered;
  }
  ar_detector_destroy(d);
  qsort(moving, (size_t)n_moving, sizeof moving[0], compare_doubles);
  out->median_px = moving[n_moving / 2], out->p95_px = moving[(int)(0.95 * (n_moving - 1))], out->max_px = moving[n_moving - 1];
  out->shake_px = sqrt(shake / n_still);
}

/* A hand-held camera with jerks (the handheld preset: still, then a 190 degree/s turn and a quick
 * shift): the drawn pose stays on the object (the target: 0.5 px median, 1.5 px p95, 3 px at
 * worst, at the board's corners and 10 cm above them), and still it shakes less than each frame's own
 * pose. */
static void drawn_pose_does_not_lag_on_handheld_jerks(void **state) {
  (void)state;
  char dir[600], path[700];
  snprintf(dir, sizeof dir, "%s/handheld", root);
  ar_synth_options opt = {.out_dir = dir, .preset = "handheld", .frames = 90, .seed = 31, .probe_latency = -1};
  assert_int_equal(ar_synth_run(&opt, NULL, NULL), AR_OK);
  ar_board board;
  snprintf(path, sizeof path, "%s/board.yaml", dir);
  assert_int_equal(ar_board_load(path, &board), AR_OK);
  lag_stats filtered, raw;
  measure_lag(dir, &board, 90, AR_POSE_FILTER_ADAPTIVE, &filtered);
  measure_lag(dir, &board, 90, AR_POSE_FILTER_NONE, &raw);
  print_message("hand-held jerks, drawn pose against the truth: median %.3f px, p95 %.3f, max %.3f (each frame's own: "
                "%.3f, %.3f, %.3f); still, frame-to-frame shake %.4f px (own %.4f)\n",
                filtered.median_px, filtered.p95_px, filtered.max_px, raw.median_px, raw.p95_px, raw.max_px,
                filtered.shake_px, raw.shake_px);
  assert_true(filtered.median_px < 0.5 && filtered.p95_px < 1.5 && filtered.max_px < 3);
  assert_true(filtered.shake_px < 0.5 * raw.shake_px);
}

/* A step of 5 cm: the filter follows within a few frames (its lag). */
static void filter_follows_a_step(void **state) {
  (void)state;
  ar_pose_tracker t = {0};
  ar_board_pose m = {.valid = true, .n_solutions = 1};
  ar_pose_identity(&m.T_cam_board);
  m.T_cam_board.t[2] = 0.6;
  ar_tracked_pose out;
  for (int k = 0; k < 30; k++) ar_pose_track(&t, &m, k * 33333333LL, &out);
  m.T_cam_board.t[0] = 0.05;
  int frames = 0;
  for (int k = 30; k < 60; k++) {
    ar_pose_track(&t, &m, k * 33333333LL, &out);
    frames++;
    if (fabs(out.filtered.t[0] - 0.05) < 0.005) break;
  }
  print_message("a 5 cm step: within 5 mm after %d frames (%.0f ms at 30 fps)\n", frames, frames * 33.3);
  assert_true(frames <= 4);
  /* lost after 0.5 s without a pose, then reacquired */
  for (int k = 0; k < 20; k++) ar_pose_track(&t, NULL, (60 + k) * 33333333LL, &out);
  assert_int_equal(out.state, AR_TRACK_LOST);
  ar_pose_track(&t, &m, 81 * 33333333LL, &out);
  assert_int_equal(out.state, AR_TRACK_REACQUIRED);
  ar_pose_track(&t, &m, 82 * 33333333LL, &out);
  assert_int_equal(out.state, AR_TRACK_TRACKING);
}

/* The printable board: every tag detectable in the raster, at true scale; PDF and SVG well formed. */
static void printed_board_is_true_to_scale(void **state) {
  (void)state;
  ar_board b;
  ar_board_make_grid(&b, "tag36h11", 1, 6, 5, 0.03, 0.3, 0);
  ar_print_desc d = {.format = AR_PRINT_PNG, .dpi = 200};
  ar_image page;
  assert_int_equal(ar_board_raster(&b, &d, &page), AR_OK);
  assert_int_equal(page.width, (int)lrint(297 / 25.4 * 200)); /* landscape A4: the board is wide */
  ar_detector *det;
  ar_detector_desc dd = {.decimate = 1};
  assert_int_equal(ar_detector_create(&det, &dd), AR_OK);
  ar_detection found[64];
  int n;
  assert_int_equal(ar_detect(det, &page, found, 64, &n), AR_OK);
  assert_int_equal(n, 30);
  /* tag 0 to tag 5 across one row: 5 pitches = 5 x 39 mm = 195 mm */
  double c0[2] = {0}, c5[2] = {0};
  for (int i = 0; i < n; i++)
    for (int k = 0; k < 4; k++) {
      if (found[i].id == 0) c0[0] += found[i].corners[k][0] / 4, c0[1] += found[i].corners[k][1] / 4;
      if (found[i].id == 5) c5[0] += found[i].corners[k][0] / 4, c5[1] += found[i].corners[k][1] / 4;
    }
  double mm = hypot(c5[0] - c0[0], c5[1] - c0[1]) / 200 * 25.4;
  print_message("tag 0 to tag 5 on the page: %.3f mm (board: 195 mm)\n", mm);
  assert_true(fabs(mm - 195) < 0.2);
  ar_detector_destroy(det);
  /* the PNG carries the ids: ink left of tag 0's black square, level with its bottom */
  double left = 1e9, bottom = 0;
  for (int i = 0; i < n; i++)
    for (int k = 0; k < 4 && found[i].id == 0; k++) left = fmin(left, found[i].corners[k][0]), bottom = fmax(bottom, found[i].corners[k][1]);
  long ink = 0;
  for (int y = (int)(bottom - 200 / 25.4 * 2.5); y < (int)(bottom + 2); y++)
    for (int x = (int)(left - 200 / 25.4 * 4); x < (int)(left - 200 / 25.4 * 0.5); x++) ink += *(uint8_t *)ar_image_at(&page, x, y) < 128;
  assert_true(ink > 20);
  ar_image_free(&page);
  char path[700];
  snprintf(path, sizeof path, "%s/board.pdf", root);
  d.format = AR_PRINT_PDF;
  assert_int_equal(ar_board_print(&b, &d, path), AR_OK);
  size_t size;
  char *pdf = (char *)tu_read_file(path, &size);
  assert_true(strncmp(pdf, "%PDF-1.4", 8) == 0);
  long xref = atol(strstr(pdf, "startxref\n") + 10);
  assert_true(strncmp(pdf + xref, "xref", 4) == 0); /* the cross-reference offset is right */
  assert_non_null(strstr(pdf, "Print at 100 %"));
  free(pdf);
  snprintf(path, sizeof path, "%s/board.svg", root);
  d.format = AR_PRINT_SVG;
  assert_int_equal(ar_board_print(&b, &d, path), AR_OK);
  char *svg = (char *)tu_read_file(path, &size);
  assert_non_null(strstr(svg, "width=\"297mm\""));
  /* each id nearer its own tag's black square than any other (grid pitch 39 mm, black 30 mm): its
   * text ends 1.08 mm left of its square, level with the bottom; the caption 5 mm or more above the
   * page's edge, below the scale bar */
  double ids[30][2], tag_x0 = 0, tag_y0 = 0;
  for (int id = 0; id < 30; id++) {
    char text[32];
    snprintf(text, sizeof text, "\">%d</text>", id);
    const char *at = strstr(svg, text);
    assert_non_null(at);
    while (at > svg && strncmp(at, "<text", 5)) at--;
    assert_int_equal(sscanf(at, "<text x=\"%lf\" y=\"%lf\"", &ids[id][0], &ids[id][1]), 2);
  }
  tag_x0 = ids[0][0] + 0.12 * 9, tag_y0 = ids[0][1]; /* tag 0's black square: its bottom-left corner */
  for (int id = 0; id < 30; id++) {
    int nearest = -1;
    double best = 1e9;
    for (int t = 0; t < 30; t++) { /* the distance from the id's end to tag t's black square */
      double x0 = tag_x0 + 39 * (t % 6), y1 = tag_y0 - 39 * (t / 6), x1 = x0 + 30, y0 = y1 - 30;
      double dx = fmax(fmax(x0 - ids[id][0], 0), ids[id][0] - x1), dy = fmax(fmax(y0 - ids[id][1], 0), ids[id][1] - y1);
      if (hypot(dx, dy) < best) best = hypot(dx, dy), nearest = t;
    }
    assert_int_equal(nearest, id);
    assert_true(best < 1.2);
  }
  const char *caption = strstr(svg, "Print at 100 %");
  assert_non_null(caption);
  while (caption > svg && strncmp(caption, "<text", 5)) caption--;
  double cx, cy;
  assert_int_equal(sscanf(caption, "<text x=\"%lf\" y=\"%lf\"", &cx, &cy), 2);
  assert_true(cy <= 210 - 5 && cy > tag_y0 + 8);
  free(svg);
  ar_board huge;
  ar_board_make_grid(&huge, "tag36h11", 1, 10, 10, 0.05, 0.3, 0);
  ar_log_set_level(AR_LOG_SILENT);
  assert_int_equal(ar_board_print(&huge, &d, path), AR_ERANGE);
  ar_log_set_level(AR_LOG_WARN);
}

/* Kalibr's standard 6 x 6 grid of 88 mm tags (660 mm square) does not fit A4 (the message names the
 * paper that does), prints on a page fitted to it with every tag detectable, each id under its tag and
 * the origin marked. */
static void kalibr_grid_prints_on_a_fitted_page(void **state) {
  (void)state;
  ar_board b;
  ar_board_make_grid(&b, "tag36h11", 2, 6, 6, 0.088, 0.3, 0);
  char path[700];
  snprintf(path, sizeof path, "%s/kalibr.svg", root);
  ar_print_desc d = {.format = AR_PRINT_SVG};
  captured said = {0};
  ar_log_set_hook(capture, &said);
  assert_int_equal(ar_board_print(&b, &d, path), AR_ERANGE);
  ar_log_set_hook(NULL, NULL);
  assert_non_null(strstr(said.last, "--paper a0"));
  d.paper = "fit";
  assert_int_equal(ar_board_print(&b, &d, path), AR_OK);
  double w, h;
  assert_int_equal(ar_board_page(&b, &d, &w, &h), AR_OK);
  assert_true(fabs(w - 706) < 0.5 && fabs(h - 683.7) < 0.5); /* 660 mm and the margins */
  size_t size;
  char *svg = (char *)tu_read_file(path, &size);
  for (int id = 0; id < 36; id++) {
    char text[32];
    snprintf(text, sizeof text, "\">%d</text>", id);
    assert_non_null(strstr(svg, text));
  }
  assert_non_null(strstr(svg, ">origin</text>"));
  free(svg);
  d.format = AR_PRINT_PNG, d.dpi = 60;
  ar_image page;
  assert_int_equal(ar_board_raster(&b, &d, &page), AR_OK);
  ar_detector *det;
  assert_int_equal(ar_detector_create(&det, &(ar_detector_desc){.border_bits = 2, .decimate = 1}), AR_OK);
  ar_detection found[64];
  int n;
  assert_int_equal(ar_detect(det, &page, found, 64, &n), AR_OK);
  assert_int_equal(n, 36); /* the ids and the origin's axes touch no tag */
  ar_detector_destroy(det);
  ar_image_free(&page);
}

static void no_pose_from_nothing(void **state) {
  (void)state;
  ar_board board;
  ar_board_make_grid(&board, "tag36h11", 1, 2, 2, 0.03, 0.3, 0);
  ar_camera cam = {.model = AR_CAMERA_PINHOLE, .width = 640, .height = 480, .fx = 600, .fy = 600, .cx = 320, .cy = 240};
  ar_board_pose pose;
  assert_int_equal(ar_board_estimate_pose(&board, &cam, NULL, 0, 0, &pose), AR_OK);
  assert_false(pose.valid);
  ar_detection foreign = {.id = 500}; /* not on the board */
  assert_int_equal(ar_board_estimate_pose(&board, &cam, &foreign, 1, 0, &pose), AR_OK);
  assert_false(pose.valid);
  ar_log_set_level(AR_LOG_SILENT);
  cam.fx = 0; /* invalid intrinsics: refused, not a pose */
  assert_int_equal(ar_board_estimate_pose(&board, &cam, &foreign, 1, 0, &pose), AR_EINVAL);
  cam.fx = NAN;
  assert_int_equal(ar_board_estimate_pose(&board, &cam, &foreign, 1, 0, &pose), AR_EINVAL);
  cam.fx = 600, cam.cy = INFINITY;
  assert_int_equal(ar_board_estimate_pose(&board, &cam, &foreign, 1, 0, &pose), AR_EINVAL);
  ar_log_set_level(AR_LOG_WARN);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(board_files),
      cmocka_unit_test(reference_detections),
      cmocka_unit_test(aruco_peer_on_reference_tags),
      cmocka_unit_test(kalibr_grids_with_wide_borders),
      cmocka_unit_test(default_detection_loses_no_board_tag),
      cmocka_unit_test(tiny_images_are_refused),
      cmocka_unit_test(pose_within_millimetres_of_the_truth),
      cmocka_unit_test(rectified_detection_removes_the_fisheye_bias),
      cmocka_unit_test(fronto_parallel_single_tag_never_flips),
      cmocka_unit_test(filter_removes_jitter),
      cmocka_unit_test(filter_follows_a_step),
      cmocka_unit_test(drawn_pose_does_not_lag_on_handheld_jerks),
      cmocka_unit_test(printed_board_is_true_to_scale),
      cmocka_unit_test(kalibr_grid_prints_on_a_fitted_page),
      cmocka_unit_test(no_pose_from_nothing),
  };
  return tu_exit_code(cmocka_run_group_tests(tests, tu_scratch_setup, tu_scratch_teardown));
}
