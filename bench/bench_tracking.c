/* arlux bench track: tag decimation against pose error and time, on a synthetic session with truth
 * (640x480, noise, MJPEG); the pose and filter's share of the time. */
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

#define FRAMES 30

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
  uint8_t *text;
  size_t size;
  if (ar_file_read(path, &text, &size)) return 1;
  char *p = strchr((char *)text, '\n') + 1;
  for (int k = 0; k < FRAMES; k++) {
    double v[14];
    for (int i = 0; i < 14; i++) v[i] = strtod(p, &p), p++;
    memcpy(f[k].truth.R, v + 2, sizeof f[k].truth.R);
    memcpy(f[k].truth.t, v + 11, sizeof f[k].truth.t);
    snprintf(path, sizeof path, "%s/scene/%06d.jpg", dir, k);
    uint8_t *bytes;
    bool degraded;
    memset(&f[k].gray, 0, sizeof f[k].gray);
    if (ar_file_read(path, &bytes, &size)) return 1;
    ar_jpeg_decode(bytes, size, AR_PIX_GRAY8, &f[k].gray, &degraded);
    free(bytes);
  }
  free(text);
  return 0;
}

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw) {
  (void)st, (void)flag, (void)ftw;
  return remove(path);
}

int ar_bench_track(bool json) {
  char dir[256];
  snprintf(dir, sizeof dir, "%s/arlux-bench-track-XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
  if (!mkdtemp(dir)) return 1;
  strcat(dir, "/s");
  ar_synth_options opt = {.out_dir = dir, .preset = "orbit", .frames = FRAMES, .seed = 3, .probe_latency = -1};
  if (ar_synth_run(&opt, NULL, NULL)) return 1;
  frame_data *f = calloc(FRAMES, sizeof *f);
  ar_board board;
  ar_camera cam;
  if (!f || load_frames(dir, f, &board, &cam)) return 1;
  bench_out b;
  bench_begin(&b, "track", json);
  static const double decimations[] = {1, 1.5, 2, 3, 4};
  for (size_t di = 0; di < sizeof decimations / sizeof decimations[0]; di++) {
    ar_detector *d;
    ar_detector_desc desc = {.decimate = decimations[di]};
    if (ar_detector_create(&d, &desc)) continue;
    ar_pose_tracker tracker = {0};
    double det_ms = 0, pose_ms = 0, t_err = 0, r_err = 0, tags = 0;
    int posed = 0;
    for (int k = 0; k < FRAMES; k++) {
      ar_detection det[64];
      int n;
      int64_t t0 = ar_now_ns();
      ar_detect(d, &f[k].gray, det, 64, &n);
      int64_t t1 = ar_now_ns();
      ar_board_pose pose;
      ar_board_estimate_pose(&board, &cam, det, n < 64 ? n : 64, 0, &pose);
      ar_tracked_pose tp;
      ar_pose_track(&tracker, &pose, k * 33333333LL, &tp);
      int64_t t2 = ar_now_ns();
      det_ms += (double)(t1 - t0) * 1e-6 / FRAMES, pose_ms += (double)(t2 - t1) * 1e-6 / FRAMES;
      tags += (double)n / FRAMES;
      if (!pose.valid) continue;
      posed++;
      t_err += ar_pose_translation_distance(&pose.T_cam_board, &f[k].truth) * 1000;
      r_err += ar_pose_rotation_angle(&pose.T_cam_board, &f[k].truth) * 180 / M_PI;
    }
    ar_detector_destroy(d);
    cJSON *row = cJSON_CreateObject();
    cJSON_AddNumberToObject(row, "decimate", decimations[di]);
    cJSON_AddNumberToObject(row, "resolution", 640);
    cJSON_AddNumberToObject(row, "tags", tags);
    cJSON_AddNumberToObject(row, "posed", posed);
    cJSON_AddNumberToObject(row, "error", posed ? t_err / posed : -1);
    cJSON_AddNumberToObject(row, "rotation_error_deg", posed ? r_err / posed : -1);
    cJSON_AddNumberToObject(row, "ms", det_ms + pose_ms);
    cJSON_AddNumberToObject(row, "detect_ms", det_ms);
    cJSON_AddNumberToObject(row, "pose_filter_ms", pose_ms);
    char text[220];
    snprintf(text, sizeof text, "640x480 decimate %.1f: %.1f tags, %d/%d posed, error %.3f mm %.4f deg, detect %.2f ms + pose and filter %.3f ms (%.1f %%)",
             decimations[di], tags, posed, FRAMES, posed ? t_err / posed : -1, posed ? r_err / posed : -1, det_ms, pose_ms,
             100 * pose_ms / det_ms);
    bench_row(&b, row, text);
  }
  for (int k = 0; k < FRAMES; k++) ar_image_free(&f[k].gray);
  free(f);
  *strrchr(dir, '/') = 0;
  nftw(dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS);
  return bench_end(&b);
}
