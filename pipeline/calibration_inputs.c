/* What the pipeline needs to know of the cameras, the board and the probe, read from a session
 * (the replay) or from a calibration folder laid out as a session's calib/ (the live run). */
#include "arpipeline.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* CALIB/response_NAME.csv, else the synthetic truth's (TRUTH/response_NAME.csv), else a gamma of 2.2
 * (each said). */
static int load_response(const char *calib, const char *truth, const char *stream, ar_response *r) {
  char path[AR_PATH_MAX + 64];
  snprintf(path, sizeof path, "%s/response_%s.csv", calib, stream);
  FILE *f = fopen(path, "r");
  if (!f) {
    snprintf(path, sizeof path, "%s/response_%s.csv", truth, stream);
    f = fopen(path, "r");
    if (f) ar_log(AR_LOG_INFO, "%s: no calibrated response; the synthetic truth %s stands in", stream, path);
  }
  if (!f) {
    ar_log(AR_LOG_WARN, "%s: no response curve (%s/response_%s.csv; `arlux calib response` makes one): a gamma of 2.2 "
                        "is assumed, so the composite's radiometry is approximate", stream, calib, stream);
    ar_response_gamma(r, 2.2);
    return AR_OK;
  }
  fclose(f);
  return ar_response_load(path, r);
}

/* The probe's camera file, its pose on the board (CALIB/probe_pose.yaml), response and scale. */
static int load_probe(const char *camera_file, const char *calib, const char *truth, ar_pipeline_desc *d) {
  if (!camera_file[0] || ar_calib_read(camera_file, &d->probe_camera, NULL)) {
    ar_log(AR_LOG_ERROR, "the probe has no usable camera file (%s)", camera_file[0] ? camera_file : "none named");
    return AR_ENOENT;
  }
  char path[AR_PATH_MAX + 64];
  ar_probe_calib pc;
  snprintf(path, sizeof path, "%s/probe_pose.yaml", calib);
  if (ar_probe_calib_read(path, &pc)) {
    ar_log(AR_LOG_ERROR, "%s: the probe's pose on the board is needed (`arlux calib probe --out %s`)", path, path);
    return AR_ENOENT;
  }
  d->T_board_probe = pc.T_board_probe;
  for (int c = 0; c < 3; c++) d->probe_scale[c] = pc.has_scale ? pc.scale[c] : 1;
  if (!pc.has_scale)
    ar_log(AR_LOG_WARN, "%s: no radiometric scale between the cameras; 1 is assumed", path);
  d->has_probe = true;
  return load_response(calib, truth, "probe", &d->probe_response);
}

static int load_scene_camera(const char *camera_file, const char *calib, const char *truth, ar_pipeline_desc *d) {
  if (!camera_file[0] || ar_calib_read(camera_file, &d->scene_camera, NULL)) {
    ar_log(AR_LOG_ERROR, "the scene camera has no usable camera file (%s)", camera_file[0] ? camera_file : "none named");
    return AR_ENOENT;
  }
  return load_response(calib, truth, "scene", &d->scene_response);
}

static int load_board(const char *path, ar_board **board) {
  *board = calloc(1, sizeof **board);
  return !*board ? AR_ENOMEM : ar_board_load(path, *board);
}

int ar_live_inputs(const char *calib_dir, const char *board_file, bool probe, const ar_scene_desc *scene,
                   ar_pipeline_desc *d, ar_board **board, ar_live_files *files) {
  *board = NULL;
  memset(files, 0, sizeof *files);
  char truth[AR_PATH_MAX + 16];
  snprintf(truth, sizeof truth, "%s/../truth", calib_dir);
  snprintf(files->scene_camera, sizeof files->scene_camera, "%s/scene.yaml", calib_dir);
  if (probe) snprintf(files->probe_camera, sizeof files->probe_camera, "%s/probe.yaml", calib_dir);
  if (probe) snprintf(files->probe_pose, sizeof files->probe_pose, "%s/probe_pose.yaml", calib_dir);
  if (board_file) snprintf(files->board, sizeof files->board, "%s", board_file);
  else {
    snprintf(files->board, sizeof files->board, "%s/board.yaml", calib_dir);
    if (access(files->board, R_OK) != 0) snprintf(files->board, sizeof files->board, "%s/../board.yaml", calib_dir);
  }
  int rc = load_scene_camera(files->scene_camera, calib_dir, truth, d);
  if (!rc && probe && !d->static_env) rc = load_probe(files->probe_camera, calib_dir, truth, d);
  if (!rc) rc = load_board(files->board, board);
  if (rc == AR_ENOENT && !*board) ar_log(AR_LOG_ERROR, "%s: a calibration folder holds scene.yaml%s (docs/calibration.md)",
                                         calib_dir, probe ? ", probe.yaml and probe_pose.yaml" : "");
  d->scene = scene, d->board = *board;
  if (rc) free(*board), *board = NULL;
  return rc;
}

int ar_replay_inputs(const char *session, const ar_scene_desc *scene, ar_pipeline_desc *d, ar_board **board) {
  *board = NULL;
  ar_session *s = calloc(1, sizeof *s);
  if (!s) return AR_ENOMEM;
  int rc = ar_session_open(session, s), cam = -1, probe = -1;
  if (!rc && (cam = ar_session_find_stream(s, "scene")) < 0) {
    ar_log(AR_LOG_ERROR, "%s: no stream named 'scene'", session);
    rc = AR_ENOTFOUND;
  }
  char calib[AR_PATH_MAX + 16], truth[AR_PATH_MAX + 16], path[AR_PATH_MAX + 300];
  snprintf(calib, sizeof calib, "%s/calib", session), snprintf(truth, sizeof truth, "%s/truth", session);
  if (!rc) {
    snprintf(path, sizeof path, "%s/%s", session, s->streams[cam].calibration);
    rc = load_scene_camera(s->streams[cam].calibration[0] ? path : "", calib, truth, d);
  }
  if (!rc && (d->scene_camera.width != s->streams[cam].width || d->scene_camera.height != s->streams[cam].height)) {
    ar_log(AR_LOG_ERROR, "%s: the scene stream is %dx%d, and its calibration %s is for %dx%d images", session,
           s->streams[cam].width, s->streams[cam].height, s->streams[cam].calibration, d->scene_camera.width,
           d->scene_camera.height);
    rc = AR_EINVAL;
  }
  if (!rc && !s->board[0]) {
    ar_log(AR_LOG_ERROR, "%s: the session names no board file", session);
    rc = AR_ENOENT;
  }
  if (!rc) {
    snprintf(path, sizeof path, "%s/%s", session, s->board);
    rc = load_board(path, board);
  }
  probe = rc ? -1 : ar_session_find_stream(s, "probe");
  if (!rc && probe >= 0 && !d->static_env) {
    snprintf(path, sizeof path, "%s/%s", session, s->streams[probe].calibration);
    rc = load_probe(s->streams[probe].calibration[0] ? path : "", calib, truth, d);
  }
  d->scene = scene;
  d->board = *board;
  free(s);
  if (rc) free(*board), *board = NULL;
  return rc;
}


int ar_probe_inputs_from_session(const char *session, ar_pipeline_desc *d, ar_live_files *files) {
  ar_session *s = calloc(1, sizeof *s);
  if (!s) return AR_ENOMEM;
  int rc = ar_session_open(session, s), probe = rc ? -1 : ar_session_find_stream(s, "probe");
  if (!rc && probe < 0) {
    ar_log(AR_LOG_ERROR, "%s: the session has no probe stream to light the scene with", session);
    rc = AR_ENOTFOUND;
  }
  char calib[AR_PATH_MAX + 16], truth[AR_PATH_MAX + 16];
  snprintf(calib, sizeof calib, "%s/calib", session), snprintf(truth, sizeof truth, "%s/truth", session);
  if (!rc) {
    snprintf(files->probe_camera, sizeof files->probe_camera, "%s/%s", session, s->streams[probe].calibration);
    snprintf(files->probe_pose, sizeof files->probe_pose, "%s/probe_pose.yaml", calib);
    rc = load_probe(s->streams[probe].calibration[0] ? files->probe_camera : "", calib, truth, d);
  }
  free(s);
  return rc;
}
