/* arlux calib probe: the probe's pose on the board and its radiometric scale against the scene
 * camera, from a session in which the probe sees the board, written as the probe file. */
#include "cli.h"

#include "arcalib.h"
#include "arcapture.h"

#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct probe_args {
  const char *out, *board, *probe_calib, *scene_calib, *probe_response, *scene_response;
  const char *probe_stream, *scene_stream, *session;
  long min_tags, tag_id;
  double max_spread_deg, tag_size, lens_height;
  bool json, level;
} probe_args;

static int parse(int argc, char **argv, probe_args *a) {
  *a = (probe_args){.probe_stream = "probe", .scene_stream = "scene", .min_tags = 2, .max_spread_deg = 1.0};
  for (int i = 2; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(&ar_cmd_calib, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    bool v = i + 1 < argc;
    char *end;
    if (strcmp(s, "--json") == 0) a->json = true;
    else if (strcmp(s, "--level") == 0) a->level = true;
    else if (strcmp(s, "--tag") == 0 && v) {
      if (!ar_cli_parse_int(argv[++i], 0, 100000, &a->tag_id)) return ar_cli_usage_error("calib", "--tag must be a tag id");
    } else if ((strcmp(s, "--tag-size") == 0 || strcmp(s, "--lens-height") == 0) && v) {
      double x = strtod(argv[++i], &end);
      if (*end || !(x >= 0 && x < 10)) return ar_cli_usage_error("calib", "%s must be metres", s);
      if (s[2] == 't') a->tag_size = x;
      else a->lens_height = x;
    }
    else if (strcmp(s, "--out") == 0 && v) a->out = argv[++i];
    else if (strcmp(s, "--board") == 0 && v) a->board = argv[++i];
    else if (strcmp(s, "--probe-calib") == 0 && v) a->probe_calib = argv[++i];
    else if (strcmp(s, "--scene-calib") == 0 && v) a->scene_calib = argv[++i];
    else if (strcmp(s, "--probe-response") == 0 && v) a->probe_response = argv[++i];
    else if (strcmp(s, "--scene-response") == 0 && v) a->scene_response = argv[++i];
    else if (strcmp(s, "--probe-stream") == 0 && v) a->probe_stream = argv[++i];
    else if (strcmp(s, "--scene-stream") == 0 && v) a->scene_stream = argv[++i];
    else if (strcmp(s, "--min-tags") == 0 && v) {
      if (!ar_cli_parse_int(argv[++i], 1, 1000, &a->min_tags)) return ar_cli_usage_error("calib", "--min-tags must be >= 1");
    } else if (strcmp(s, "--max-spread") == 0 && v) {
      a->max_spread_deg = strtod(argv[++i], &end);
      if (*end || !(a->max_spread_deg > 0)) return ar_cli_usage_error("calib", "--max-spread must be degrees > 0");
    } else if (s[0] == '-') return ar_cli_usage_error("calib", "unknown option '%s'", s);
    else if (!a->session) a->session = s;
    else return ar_cli_usage_error("calib", "'%s' is extra (probe takes one session)", s);
  }
  if (!a->out || !a->session) return ar_cli_usage_error("calib", "probe needs --out FILE and a session");
  if (a->level && !(a->tag_size > 0)) return ar_cli_usage_error("calib", "--level needs --tag ID and --tag-size M");
  if (!a->probe_response != !a->scene_response)
    return ar_cli_usage_error("calib", "--probe-response and --scene-response go together");
  return -1;
}

/* The loaded inputs: given, or the session's own (its board file and its streams' calibrations). */
typedef struct probe_inputs {
  ar_board board;
  ar_camera probe, scene;
  ar_response probe_response, scene_response;
  bool has_scene, has_responses;
} probe_inputs;

static const char *session_file(const char *dir, const char *rel, char *buf, size_t size) {
  if (!rel || !rel[0]) return NULL;
  snprintf(buf, size, "%s/%s", dir, rel);
  return buf;
}

static int load_inputs(const probe_args *a, probe_inputs *in) {
  ar_session s;
  if (ar_session_open(a->session, &s)) return ar_cli_fail("calib", "%s: not a readable session", a->session);
  int kp = ar_session_find_stream(&s, a->probe_stream), ks = ar_session_find_stream(&s, a->scene_stream);
  if (kp < 0) return ar_cli_fail("calib", "%s: no stream '%s'", a->session, a->probe_stream);
  char b1[AR_PATH_MAX], b2[AR_PATH_MAX], b3[AR_PATH_MAX];
  const char *board = a->board ? a->board : session_file(a->session, s.board, b1, sizeof b1);
  const char *pc = a->probe_calib ? a->probe_calib : session_file(a->session, s.streams[kp].calibration, b2, sizeof b2);
  const char *sc = a->scene_calib ? a->scene_calib
                                  : (ks >= 0 ? session_file(a->session, s.streams[ks].calibration, b3, sizeof b3) : NULL);
  if (!board) return ar_cli_usage_error("calib", "%s has no board file: give --board", a->session);
  if (!pc) return ar_cli_usage_error("calib", "stream '%s' has no calibration: give --probe-calib", a->probe_stream);
  if (ar_board_load(board, &in->board)) return ar_cli_fail("calib", "%s: not a usable board file", board);
  if (ar_calib_read(pc, &in->probe, NULL)) return ar_cli_fail("calib", "%s: not a usable camera file", pc);
  if (in->probe.model != AR_CAMERA_FISHEYE) ar_log(AR_LOG_WARN, "%s: the probe's camera is not a fisheye", pc);
  in->has_scene = sc && ar_calib_read(sc, &in->scene, NULL) == AR_OK;
  if (a->level && !in->has_scene) return ar_cli_fail("calib", "--level needs the scene camera's calibration (--scene-calib)");
  if (!a->probe_response) return -1;
  if (!in->has_scene) return ar_cli_fail("calib", "the radiometric scale needs the scene camera's calibration (--scene-calib)");
  if (ar_response_load(a->probe_response, &in->probe_response))
    return ar_cli_fail("calib", "%s: not a usable response file", a->probe_response);
  if (ar_response_load(a->scene_response, &in->scene_response))
    return ar_cli_fail("calib", "%s: not a usable response file", a->scene_response);
  in->has_responses = true;
  return -1;
}

static void report(const probe_args *a, const ar_probe_calib *c) {
  double rv[3];
  ar_pose_to_rvec(&c->T_board_probe, rv);
  const double *t = c->T_board_probe.t;
  if (a->json) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddItemToObject(o, "R_board_probe", cJSON_CreateDoubleArray(c->T_board_probe.R, 9));
    cJSON_AddItemToObject(o, "t_board_probe", cJSON_CreateDoubleArray(t, 3));
    cJSON_AddNumberToObject(o, "frames", c->frames);
    cJSON_AddNumberToObject(o, "rms_px", c->rms_px);
    cJSON_AddNumberToObject(o, "spread_deg", c->spread_deg);
    cJSON_AddNumberToObject(o, "spread_m", c->spread_m);
    if (c->has_scale) {
      cJSON_AddItemToObject(o, "radiometric_scale", cJSON_CreateDoubleArray(c->scale, 3));
      cJSON_AddItemToObject(o, "radiometric_scale_spread", cJSON_CreateDoubleArray(c->scale_spread, 3));
      cJSON_AddNumberToObject(o, "radiometric_samples", c->scale_samples);
    }
    cJSON_AddStringToObject(o, "out", a->out);
    ar_cli_print_json(o);
    return;
  }
  if (ar_cli_quiet) return;
  fprintf(stderr, "calib: probe pose from %d frames: t_board_probe = (%.4f, %.4f, %.4f) m, rotation vector (%.3f, "
                  "%.3f, %.3f) deg; rms %.3f px, spread %.3f deg %.2f mm\n",
          c->frames, t[0], t[1], t[2], rv[0] * 180 / M_PI, rv[1] * 180 / M_PI, rv[2] * 180 / M_PI, c->rms_px,
          c->spread_deg, c->spread_m * 1e3);
  if (c->has_scale)
    fprintf(stderr, "calib: radiometric scale (scene units per probe unit) %.4f %.4f %.4f from %d samples (MAD %.1f %%)\n",
            c->scale[0], c->scale[1], c->scale[2], c->scale_samples, 100 * c->scale_spread[1]);
  fprintf(stderr, "calib: wrote %s\n", a->out);
}

int calib_probe(int argc, char **argv) {
  probe_args a;
  int status = parse(argc, argv, &a);
  if (status >= 0) return status;
  if ((status = ar_cli_require_session("calib", a.session)) >= 0) return status;
  probe_inputs *in = calloc(1, sizeof *in);
  if (!in) return ar_cli_fail("calib", "out of memory");
  status = load_inputs(&a, in);
  ar_probe_calib c;
  if (status < 0) {
    ar_probe_calib_desc d = {.session = a.session, .probe_stream = a.probe_stream, .scene_stream = a.scene_stream,
                             .board = &in->board, .probe_camera = &in->probe, .scene_camera = in->has_scene ? &in->scene : NULL,
                             .probe_response = in->has_responses ? &in->probe_response : NULL,
                             .scene_response = in->has_responses ? &in->scene_response : NULL, .min_tags = (int)a.min_tags,
                             .level = a.level, .tag_id = (int)a.tag_id, .tag_size = a.tag_size, .lens_height = a.lens_height};
    int rc = ar_probe_calibrate_session(&d, &c);
    if (rc) status = ar_cli_fail("calib", "%s: no probe pose: %s (see the message above)", a.session, ar_strerror(rc));
  }
  if (status < 0 && c.spread_deg > a.max_spread_deg)
    status = ar_cli_fail("calib", "%s: the probe's per-frame poses spread %.2f deg (over --max-spread %.2f): did it move? "
                         "nothing written", a.session, c.spread_deg, a.max_spread_deg);
  if (status < 0 && ar_probe_calib_write(a.out, &c)) status = ar_cli_fail("calib", "%s: not written", a.out);
  if (status < 0) {
    report(&a, &c);
    status = EXIT_OK;
  }
  free(in);
  return status;
}
