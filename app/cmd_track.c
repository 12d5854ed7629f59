/* arlux track: tags and the board's pose in images or in a session's scene stream. */
#include "cli.h"

#include "arcalib.h"
#include "arcapture.h"
#include "artracking.h"

#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

const ar_command ar_cmd_track = {
    "track", "AprilTag detections and the board's pose, per frame",
    "usage: arlux track [--board FILE] [--calib CAM.yaml] [--stream NAME] [--decimate D]\n"
    "                   [--border-bits 1|2] [--pose-filter adaptive|none] [--preview FILE.png] [--json]\n"
    "                   (IMAGE... | SESSION)\n\n"
    "Detects the board's tags (libapriltag), estimates T_cam_board from all their corners (PnP,\n"
    "outlier tags dropped), filters it over time, and prints per frame the tags (id, corners in\n"
    "OpenCV's pixel convention), the pose, its reprojection RMS and the tracking state. A SESSION\n"
    "uses its own board.yaml and stream calibration unless --board / --calib are given. A board\n"
    "file: `arlux board --help`. A camera file (CAM.yaml) is OpenCV FileStorage YAML with at least\n"
    "image_width, image_height, camera_matrix (3x3) and distortion_coefficients (4, 5 or 8;\n"
    "distortion_model: fisheye with 4 for Kannala-Brandt), or ROS camera_info or Kalibr camchain YAML\n"
    "(docs/calibration.md; `arlux calib intrinsics` writes one).\n"
    "  --stream NAME   the session's stream (default scene)\n"
    "  --decimate D    libapriltag's quad_decimate (default 2; 1 for the most accurate corners); a frame\n"
    "                  where a tag of the board in view is missed is detected again at 1\n"
    "  --border-bits B 2 for Kalibr AprilGrids (default: the board file's)\n"
    "  --pose-filter F the filtered pose: adaptive (default: smooths a still camera, follows a moving one\n"
    "                  within 0.1 px beyond its noise; docs/tracking.md) or none (each frame's own pose)\n"
    "  --preview FILE  a picture of the last frame: the tags with their ids, the board's axes (x red,\n"
    "                  y green, z blue) and its corners reprojected through the pose (magenta)\n",
    cmd_track};

typedef struct track_args {
  const char *board, *calib, *stream, *preview;
  double decimate;
  int border_bits;
  enum ar_pose_filter pose_filter;
  bool json;
  int n_inputs;
  char **inputs;
} track_args;

static int parse(int argc, char **argv, track_args *a) {
  *a = (track_args){.stream = "scene"};
  a->inputs = calloc((size_t)argc, sizeof *a->inputs);
  for (int i = 1; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(&ar_cmd_track, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    if (strcmp(s, "--json") == 0) a->json = true;
    else if (s[0] == '-' && i + 1 >= argc) return ar_cli_usage_error("track", "option '%s' needs a value", s);
    else if (strcmp(s, "--board") == 0) a->board = argv[++i];
    else if (strcmp(s, "--calib") == 0) a->calib = argv[++i];
    else if (strcmp(s, "--stream") == 0) a->stream = argv[++i];
    else if (strcmp(s, "--preview") == 0) {
      a->preview = argv[++i];
      int rc = ar_preview_check_name("track", a->preview);
      if (rc >= 0) return rc;
    }
    else if (strcmp(s, "--decimate") == 0) {
      char *end;
      a->decimate = strtod(argv[++i], &end);
      if (*end || !(a->decimate >= 1 && a->decimate <= 8)) return ar_cli_usage_error("track", "--decimate '%s' is not in 1..8", argv[i]);
    } else if (strcmp(s, "--pose-filter") == 0 && i + 1 < argc) {
      if (!ar_pose_filter_parse(argv[++i], &a->pose_filter))
        return ar_cli_usage_error("track", "--pose-filter '%s' is neither adaptive nor none", argv[i]);
    } else if (strcmp(s, "--border-bits") == 0) {
      long v;
      if (!ar_cli_parse_int(argv[++i], 1, 2, &v)) return ar_cli_usage_error("track", "--border-bits '%s' is not 1 or 2", argv[i]);
      a->border_bits = (int)v;
    } else if (s[0] == '-') return ar_cli_usage_error("track", "unknown option '%s'", s);
    else a->inputs[a->n_inputs++] = argv[i];
  }
  if (a->n_inputs == 0) return ar_cli_usage_error("track", "no images or session given");
  return -1;
}

static cJSON *pose_json(const ar_pose *T) {
  cJSON *o = cJSON_CreateObject();
  double rv[3];
  ar_pose_to_rvec(T, rv);
  cJSON_AddItemToObject(o, "R", cJSON_CreateDoubleArray(T->R, 9));
  cJSON_AddItemToObject(o, "t_m", cJSON_CreateDoubleArray(T->t, 3));
  cJSON_AddItemToObject(o, "rvec", cJSON_CreateDoubleArray(rv, 3));
  return o;
}

typedef struct tracker_ctx {
  const track_args *a;
  ar_board board;
  ar_camera cam;
  ar_detector *det;
  ar_pose_tracker tracker;
  cJSON *frames; /* --json */
  ar_image gray;
  ar_image picture; /* --preview: the last frame's */
  int index;
} tracker_ctx;

static void report(tracker_ctx *t, const char *name, int64_t t_ns, const ar_detection *det, int n,
                   const ar_board_pose *pose, const ar_tracked_pose *tp, int unseen) {
  if (t->a->json) {
    cJSON *f = cJSON_CreateObject();
    cJSON_AddNumberToObject(f, "index", t->index);
    cJSON_AddStringToObject(f, "source", name);
    cJSON_AddNumberToObject(f, "t_ns", (double)t_ns);
    cJSON *tags = cJSON_AddArrayToObject(f, "tags");
    for (int i = 0; i < n; i++) {
      cJSON *o = cJSON_CreateObject();
      cJSON_AddNumberToObject(o, "id", det[i].id);
      cJSON_AddItemToObject(o, "corners", cJSON_CreateDoubleArray(&det[i].corners[0][0], 8));
      cJSON_AddItemToArray(tags, o);
    }
    if (pose->valid) {
      cJSON *p = pose_json(&tp->raw);
      cJSON_AddNumberToObject(p, "rms_px", pose->rms_px);
      cJSON_AddNumberToObject(p, "tags", pose->tags);
      cJSON_AddNumberToObject(p, "rejected", pose->rejected);
      cJSON_AddItemToObject(p, "covariance", cJSON_CreateDoubleArray(pose->covariance, 36));
      cJSON_AddItemToObject(f, "pose", p);
      cJSON_AddNumberToObject(f, "board_tags_unseen", unseen);
    } else {
      cJSON_AddStringToObject(f, "no_pose", pose->no_pose);
    }
    if (tp->state == AR_TRACK_TRACKING || tp->state == AR_TRACK_REACQUIRED || tp->valid)
      cJSON_AddItemToObject(f, "filtered", pose_json(&tp->filtered));
    cJSON_AddStringToObject(f, "state", ar_track_state_name(tp->state));
    cJSON_AddItemToArray(t->frames, f);
    return;
  }
  printf("%4d %s: %d tag%s", t->index, name, n, n == 1 ? "" : "s");
  if (pose->valid)
    printf(", t = (%.4f, %.4f, %.4f) m, rms %.3f px over %d tag%s%s", tp->raw.t[0], tp->raw.t[1], tp->raw.t[2],
           pose->rms_px, pose->tags, pose->tags == 1 ? "" : "s", unseen ? "" : ", every board tag in view found");
  else
    printf(", no pose (%s)", pose->no_pose);
  if (pose->valid && unseen) printf(", %d board tag%s in view not found", unseen, unseen == 1 ? "" : "s");
  printf(", %s\n", ar_track_state_name(tp->state));
}

static void process(tracker_ctx *t, const char *name, int64_t t_ns) {
  ar_detection det[256];
  int n = 0, unseen = 0;
  ar_board_pose pose;
  ar_detect_board(t->det, &t->gray, &t->board, &t->cam, det, 256, &n, &pose, &unseen);
  ar_tracked_pose tp;
  ar_pose_track(&t->tracker, &pose, t_ns, &tp);
  report(t, name, t_ns, det, n, &pose, &tp, unseen);
  if (t->a->preview) {
    ar_image_free(&t->picture);
    if (ar_preview_tags(&t->gray, det, n, &t->board, &t->cam, &pose, &t->picture)) ar_image_free(&t->picture);
  }
  t->index++;
}

static int decode(const uint8_t *bytes, size_t size, ar_image *gray) {
  ar_image_free(gray);
  return ar_cli_decode_image(bytes, size, AR_PIX_GRAY8, gray);
}

static int run_session(tracker_ctx *t, const char *dir) {
  ar_session s;
  if (ar_session_open(dir, &s)) return ar_cli_fail("track", "%s: not a readable session", dir);
  int k = ar_session_find_stream(&s, t->a->stream);
  if (k < 0) return ar_cli_fail("track", "%s: no stream '%s'", dir, t->a->stream);
  ar_frame_reader *r;
  if (ar_frame_reader_open(&r, &s, k)) return ar_cli_fail("track", "%s: the stream's index cannot be read", dir);
  ar_recorded_frame f;
  int damaged = 0;
  while (ar_frame_reader_next(r, &f) == AR_OK) {
    if (decode(f.bytes, f.size, &t->gray)) { /* named, counted, never dropped without a word */
      ar_log(AR_LOG_WARN, "%s/%s/%s: %s: skipped", dir, t->a->stream, f.filename, ar_cli_decode_reason);
      damaged++;
      continue;
    }
    process(t, f.filename, f.meta.t_ns);
  }
  ar_frame_reader_close(r);
  if (damaged) ar_log(AR_LOG_WARN, "%s: %d damaged frame%s skipped", dir, damaged, damaged == 1 ? "" : "s");
  return EXIT_OK;
}

/* The board and camera: given, or the session's own (the stream's calibration). */
static int load_models(tracker_ctx *t, const char *session) {
  char board_path[AR_PATH_MAX], calib_path[AR_PATH_MAX];
  const char *board = t->a->board, *calib = t->a->calib;
  ar_session s;
  bool opened = session && ar_session_open(session, &s) == AR_OK;
  if (opened) {
    int k = ar_session_find_stream(&s, t->a->stream);
    if (k < 0) return ar_cli_fail("track", "%s: no stream '%s' (it has %s%s%s)", session, t->a->stream, s.streams[0].name,
                                  s.n_streams > 1 ? ", " : "", s.n_streams > 1 ? s.streams[1].name : "");
    if (!board && s.board[0]) snprintf(board_path, sizeof board_path, "%s/%s", session, s.board), board = board_path;
    if (!calib && s.streams[k].calibration[0])
      snprintf(calib_path, sizeof calib_path, "%s/%s", session, s.streams[k].calibration), calib = calib_path;
    if (!board || !calib)
      return ar_cli_usage_error("track", "%s names no %s: give %s", session, !board ? "board file" : "calibration for its stream",
                                !board ? "--board FILE" : "--calib CAM.yaml");
  }
  if (!board || !calib) return ar_cli_usage_error("track", "--board and --calib are needed for images");
  if (ar_board_load(board, &t->board)) return ar_cli_fail("track", "%s: not a usable board file", board);
  if (ar_calib_read(calib, &t->cam, NULL)) return ar_cli_fail("track", "%s: not a usable camera file", calib);
  int k = opened ? ar_session_find_stream(&s, t->a->stream) : -1;
  if (k >= 0 && (s.streams[k].width != t->cam.width || s.streams[k].height != t->cam.height))
    return ar_cli_fail("track", "%s: stream '%s' is %dx%d, and the calibration %s is for %dx%d images", session, t->a->stream,
                       s.streams[k].width, s.streams[k].height, calib, t->cam.width, t->cam.height);
  return -1;
}

int cmd_track(int argc, char **argv) {
  track_args a;
  int status = parse(argc, argv, &a);
  if (status >= 0) {
    free(a.inputs);
    return status;
  }
  tracker_ctx t = {.a = &a};
  const char *session = a.n_inputs == 1 && ar_cli_is_session(a.inputs[0]) ? a.inputs[0] : NULL;
  struct stat st;
  bool one_missing = a.n_inputs == 1 && !session && stat(a.inputs[0], &st) != 0;
  const char *dot = a.n_inputs == 1 ? strrchr(a.inputs[0], '.') : NULL;
  bool image_name = dot && (!strcasecmp(dot, ".jpg") || !strcasecmp(dot, ".jpeg") || !strcasecmp(dot, ".png"));
  if (one_missing && ((a.board && a.calib) || !image_name)) status = ar_cli_fail("track", "%s: no such session or image", a.inputs[0]);
  else if (a.n_inputs == 1 && !session && S_ISDIR(st.st_mode)) status = ar_cli_require_session("track", a.inputs[0]);
  else status = load_models(&t, session);
  if (status < 0) ar_pose_tracker_init(&t.tracker, &t.cam, &t.board, a.pose_filter);
  ar_detector_desc d = {.decimate = a.decimate, .border_bits = a.border_bits ? a.border_bits : t.board.border_bits,
                        .family = t.board.family[0] ? t.board.family : NULL};
  if (status < 0 && ar_detector_create(&t.det, &d)) status = ar_cli_fail("track", "the detector cannot be made");
  if (status < 0) {
    t.frames = cJSON_CreateArray();
    if (session) {
      status = run_session(&t, session);
    } else {
      for (int i = 0; i < a.n_inputs; i++) {
        uint8_t *bytes;
        size_t size;
        if (ar_input_read(a.inputs[i], 0, &bytes, &size) || decode(bytes, size, &t.gray)) {
          if (bytes) free(bytes);
          status = ar_cli_fail("track", "%s: %s", a.inputs[i], bytes ? ar_cli_decode_reason : "cannot be read");
          break;
        }
        free(bytes);
        if (t.gray.width != t.cam.width || t.gray.height != t.cam.height) {
          status = ar_cli_fail("track", "%s: %dx%d pixels, and the calibration %s is for %dx%d images", a.inputs[i],
                               t.gray.width, t.gray.height, a.calib, t.cam.width, t.cam.height);
          break;
        }
        process(&t, a.inputs[i], (int64_t)i * 33333333LL);
      }
      if (status < 0) status = EXIT_OK;
    }
    if (a.preview && status == EXIT_OK) {
      if (!t.picture.data) status = ar_cli_fail("track", "%s: no frame to draw", a.preview);
      else if (ar_preview_write(a.preview, &t.picture)) status = ar_cli_fail("track", "%s: not written", a.preview);
    }
    if (a.json && status == EXIT_OK) {
      cJSON *root = cJSON_CreateObject();
      cJSON_AddItemToObject(root, "frames", t.frames);
      t.frames = NULL;
      ar_cli_print_json(root);
    }
    cJSON_Delete(t.frames);
  }
  ar_image_free(&t.gray);
  ar_image_free(&t.picture);
  ar_detector_destroy(t.det);
  free(a.inputs);
  return status;
}
