/* arlux calib: calibration files (converting between OpenCV, ROS and Kalibr), a camera's response
 * curve from a bracket of stills, and the intrinsics and probe actions (cmd_calib_intrinsics.c,
 * cmd_calib_probe.c). */
#include "cli.h"

#include "arcalib.h"
#include "arcapture.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const ar_command ar_cmd_calib = {
    "calib", "calibration: arlux calib intrinsics|response|probe|material|convert ...",
    "usage: arlux calib intrinsics --out CAM.yaml [--model pinhole|rational|fisheye]\n"
    "                              [--board FILE | --chessboard COLSxROWS --square M] [--stream NAME]\n"
    "                              [--every N] [--min-tags N] [--max-rms PX] [--preview PNG] [--json]\n"
    "                              (SESSION | IMAGE... | --device DEV [--views N] [--duration S] [--size WxH]\n"
    "                                                 [--window] [--screenshot PNG])\n"
    "       arlux calib convert --to opencv|ros|kalibr IN OUT\n"
    "       arlux calib response --out RESPONSE.csv [--method debevec|robertson] [--samples N]\n"
    "                            [--smoothness L] [--steps N]\n"
    "                            (IMAGE:SECONDS ... | SESSION [--stream NAME])\n"
    "       arlux calib probe --out PROBE.yaml [--board FILE] [--probe-calib CAM.yaml] [--scene-calib CAM.yaml]\n"
    "                         [--probe-response CSV --scene-response CSV] [--probe-stream NAME]\n"
    "                         [--scene-stream NAME] [--min-tags N] [--max-spread DEG] [--json]\n"
    "                         [--level --tag ID --tag-size M [--lens-height M]] SESSION\n"
    "       arlux calib material --out FILE [--scene FILE] [--frames A:B] [--stride PX] [--max-samples N]\n"
    "                            [--seed N] [--population N] [--evaluations N] [--preview PNG]\n"
    "                            [--env MAP [--env-format F] [--env-rotate DEG] [--env-scale K]]\n"
    "                            [--paper-albedo A] [--json] SESSION\n\n"
    "convert: reads a camera calibration in OpenCV FileStorage YAML, ROS camera_info YAML or Kalibr\n"
    "camchain YAML (the format is recognised from the content) and writes it in another, every value\n"
    "kept exactly; a camera Kalibr cannot hold (k3, rational terms) is refused, not truncated.\n\n"
    "intrinsics: detects the AprilTag board (the session's own, or --board) or a chessboard (COLSxROWS\n"
    "inner corners, M metres apart; OpenCV's corner finder, sub-pixel refined) in every N-th frame of\n"
    "the stream (default scene) or in the images, keeps views with at least --min-tags tags (4),\n"
    "skips repeated views (the same points within 1 px) and damaged JPEGs,\n"    "live from --device: takes a view by itself whenever the target covers 2 new cells of a 10x10\n"
    "grid over the image or has moved by 5 % of the diagonal from every view taken (the coverage map on\n"
    "a terminal; --window shows the frames, the grid and the target's corners, Esc or Q stops it,\n"
    "--screenshot PNG saves its last image), until N views (25), S seconds (120), Ctrl-C or the camera stops;\n"
    "solves with OpenCV (pinhole: 5 terms, rational: 8, fisheye: Kannala-Brandt), drops and names\n"
    "views far worse than the rest, and writes an OpenCV calibration file unless the RMS is over\n"
    "--max-rms (1 px). Skipped images are named.\n\n"
    "response: recovers the camera's inverse response (Debevec & Malik 1997) from two or more\n"
    "PNG/JPEG stills of a static scene, each with its exposure time in seconds, or from a session's\n"
    "stream (default probe: frames whose exposure was held 8 frames running or that are in a\n"
    "completed bracket, averaged per exposure time), and writes it as\n"
    "the 'value,r,g,b' CSV that `arlux fuse --response` reads (X(128) = 1 per channel). The scene\n"
    "needs flat areas from dark to bright; N sample pixels (default 150), smoothness L (default 30).\n"
    "--method robertson: Robertson, Borman & Stevenson's estimate (up to --steps N, default 30, as\n"
    "OpenCV's CalibrateRobertson); far less accurate on noisy brackets (docs/calibration.md).\n\n"
    "probe: the probe's pose on the board (T_board_probe) from the session's probe frames that see\n"
    "the board (at least --min-tags tags, default 2; near its horizon is fine), the mean over frames;\n"
    "with both responses, the radiometric scale: scene radiance over probe radiance on the board's\n"
    "white paper, from frames whose exposure has been fixed for 8 frames. Nothing is written when the\n"
    "per-frame poses spread more than --max-spread degrees (default 1). --level, for a probe that\n"
    "cannot see the board: it stands level on a base printed with tag ID (not on the board) whose x\n"
    "is the probe image's x; the scene camera's views of board and tag give its yaw and position, the\n"
    "lens --lens-height above the tag's centre.\n\n"
    "material: the table's Phong material from the scene frames (docs/calibration.md), lit by the\n"
    "session's probe brackets or, for footage without a probe, by --env MAP (an HDR map of the room\n"
    "taken where the table stands, as replay's --env; board frame, azimuth 0 along the board's x). Where\n"
    "the index has no exposure (imported footage), each frame's exposure and white balance come from the\n"
    "board's paper (--paper-albedo, default 0.85): the table is then measured against the paper.\n",
    cmd_calib};

static int calib_convert(int argc, char **argv) {
  const char *to = NULL, *in = NULL, *out = NULL;
  for (int i = 2; i < argc; i++) {
    int c = ar_cli_common_flag(&ar_cmd_calib, argv[i]);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    if (strcmp(argv[i], "--to") == 0 && i + 1 < argc) to = argv[++i];
    else if (argv[i][0] == '-') return ar_cli_usage_error("calib", "unknown option '%s'", argv[i]);
    else if (!in) in = argv[i];
    else if (!out) out = argv[i];
    else return ar_cli_usage_error("calib", "'%s' is extra", argv[i]);
  }
  ar_calib_format f = ar_calib_format_named(to);
  if (!f) return ar_cli_usage_error("calib", "--to must be opencv, ros or kalibr");
  if (!in || !out) return ar_cli_usage_error("calib", "convert needs IN and OUT");
  ar_camera cam;
  ar_calib_format from;
  if (ar_calib_read(in, &cam, &from)) return ar_cli_fail("calib", "%s: not a usable calibration file", in);
  int rc = ar_calib_write(out, f, &cam);
  if (rc) return ar_cli_fail("calib", "%s: not written: %s", out, ar_strerror(rc));
  if (!ar_cli_quiet) fprintf(stderr, "calib: %s -> %s (%s)\n", in, out, to);
  return EXIT_OK;
}

#define MAX_STILLS AR_SESSION_STILLS_MAX

/* The stills of a response calibration: IMAGE:SECONDS arguments, or a session's stream. */
static int read_bracket(char **inputs, int n, const char *stream, ar_session_stills *st) {
  memset(st, 0, sizeof *st);
  if (n == 1 && ar_cli_is_session(inputs[0])) {
    if (ar_session_stills_read(inputs[0], stream, 0, st))
      return ar_cli_fail("calib", "%s: no bracket read from stream '%s' (see the message above)", inputs[0], stream);
    if (st->n < 2)
      return ar_cli_fail("calib", "%s: stream '%s' has %d exposure time%s held long enough to be known (8 frames running, "
                         "or in a completed bracket): at least 2 are needed", inputs[0], stream, st->n, st->n == 1 ? "" : "s");
    for (int i = 0; i < st->n && !ar_cli_quiet; i++)
      fprintf(stderr, "calib: %s: %.6g s: the mean of %d frames\n", inputs[0], st->seconds[i], st->frames[i]);
    return -1;
  }
  if (n < 2) return ar_cli_usage_error("calib", "response needs a session or at least two IMAGE:SECONDS");
  st->n = n;
  return ar_cli_read_stills("calib", inputs, n, st->images, st->seconds);
}

static int calib_response(int argc, char **argv) {
  const char *out = NULL, *stream = "probe";
  ar_response_desc desc = {0};
  ar_robertson_desc rdesc = {0};
  bool robertson = false;
  char *inputs[MAX_STILLS];
  int n = 0;
  for (int i = 2; i < argc; i++) {
    int c = ar_cli_common_flag(&ar_cmd_calib, argv[i]);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    long v;
    if (strcmp(argv[i], "--out") == 0 && i + 1 < argc) out = argv[++i];
    else if (strcmp(argv[i], "--stream") == 0 && i + 1 < argc) stream = argv[++i];
    else if (strcmp(argv[i], "--method") == 0 && i + 1 < argc) {
      const char *m = argv[++i];
      if (strcmp(m, "debevec") != 0 && strcmp(m, "robertson") != 0)
        return ar_cli_usage_error("calib", "--method '%s' is neither debevec nor robertson", m);
      robertson = m[0] == 'r';
    } else if (strcmp(argv[i], "--steps") == 0 && i + 1 < argc) {
      if (!ar_cli_parse_int(argv[++i], 1, 100000, &v)) return ar_cli_usage_error("calib", "--steps must be 1..100000");
      rdesc.max_steps = (int)v;
    } else if (strcmp(argv[i], "--samples") == 0 && i + 1 < argc) {
      if (!ar_cli_parse_int(argv[++i], 20, 2000, &v)) return ar_cli_usage_error("calib", "--samples must be 20..2000");
      desc.samples = (int)v;
    } else if (strcmp(argv[i], "--smoothness") == 0 && i + 1 < argc) {
      char *end;
      desc.smoothness = strtod(argv[++i], &end);
      if (*end || !(desc.smoothness > 0 && desc.smoothness < 1e6))
        return ar_cli_usage_error("calib", "--smoothness must be a number > 0");
    } else if (argv[i][0] == '-') return ar_cli_usage_error("calib", "unknown option '%s'", argv[i]);
    else if (n == MAX_STILLS) return ar_cli_usage_error("calib", "at most %d images", MAX_STILLS);
    else inputs[n++] = argv[i];
  }
  if (!out || n < 1) return ar_cli_usage_error("calib", "response needs --out FILE and a session or at least two IMAGE:SECONDS");
  ar_session_stills st;
  int status = read_bracket(inputs, n, stream, &st);
  const ar_image *ptrs[AR_SESSION_STILLS_MAX];
  for (int i = 0; i < st.n; i++) ptrs[i] = &st.images[i];
  int shorter, longer;
  if (status < 0 && ar_hdr_check_order(ptrs, st.seconds, st.n, &shorter, &longer)) {
    bool stills = !ar_cli_is_session(inputs[0]);
    status = ar_cli_fail("calib", "%s (%g s) is not brighter than %s (%g s), a shorter exposure: the exposure times are swapped or wrong",
                         stills ? inputs[longer] : "the frames", st.seconds[longer], stills ? inputs[shorter] : "those",
                         st.seconds[shorter]);
  }
  ar_response r;
  int steps = 0;
  if (status < 0 && (robertson ? ar_response_recover_robertson(ptrs, st.seconds, st.n, &rdesc, r.exposure, &steps)
                               : ar_response_recover(ptrs, st.seconds, st.n, &desc, r.exposure)))
    status = ar_cli_fail("calib", "no response recovered from these %d images (see the message above)", st.n);
  const char *note = robertson ? "inverse response recovered by arlux calib response (Robertson, Borman & Stevenson 2003); X(128) = 1"
                               : "inverse response recovered by arlux calib response (Debevec & Malik 1997); X(128) = 1";
  if (status < 0 && ar_response_save(out, &r, note)) status = ar_cli_fail("calib", "%s: not written", out);
  if (status < 0 && robertson && !ar_cli_quiet) fprintf(stderr, "calib: Robertson: %d steps\n", steps);
  if (status < 0) {
    status = EXIT_OK;
    if (!ar_cli_quiet)
      fprintf(stderr, "calib: response from %d images -> %s (X(64)/X(128) = %.3f %.3f %.3f)\n", st.n, out,
              r.exposure[0][64], r.exposure[1][64], r.exposure[2][64]);
  }
  ar_session_stills_free(&st);
  return status;
}

/* `calib SUB --help`: SUB's usage lines and its paragraph of the calib page, not the whole page. */
static void print_action_help(const char *action) {
  char usage_key[64], para_key[64];
  snprintf(usage_key, sizeof usage_key, "arlux calib %s ", action);
  snprintf(para_key, sizeof para_key, "%s:", action);
  const char *text = ar_cmd_calib.usage;
  bool in_usage = false, in_para = false, first = true;
  for (const char *line = text; *line;) {
    const char *end = strchr(line, '\n');
    size_t len = end ? (size_t)(end - line) : strlen(line);
    bool starts_usage = len > 0 && strstr(line, "arlux calib ") && strstr(line, "arlux calib ") < line + len;
    if (starts_usage) in_usage = strncmp(strstr(line, "arlux calib "), usage_key, strlen(usage_key)) == 0;
    else if (len == 0) in_usage = false;
    if (len == 0) in_para = false;
    else if (!in_para && !starts_usage && line[0] != ' ' && strncmp(line, para_key, strlen(para_key)) == 0)
      in_para = true, printf("\n");
    if (in_usage || in_para) {
      if (in_usage && starts_usage) printf("%s", first ? "usage: " : "       "), first = false;
      const char *from = in_usage && starts_usage ? strstr(line, "arlux calib ") : line;
      printf("%.*s\n", (int)(len - (size_t)(from - line)), from);
    }
    line = end ? end + 1 : line + len;
  }
}

int cmd_calib(int argc, char **argv) {
  if (argc < 2) return ar_cli_usage_error("calib", "no action given (intrinsics, response, probe, material, convert)");
  if (ar_cli_common_flag(&ar_cmd_calib, argv[1]) > 0) return EXIT_OK;
  static const char *const actions[] = {"convert", "response", "intrinsics", "probe", "material", NULL};
  for (int i = 2; i < argc; i++)
    if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h"))
      for (int a = 0; actions[a]; a++)
        if (!strcmp(argv[1], actions[a])) return print_action_help(actions[a]), EXIT_OK;
  if (strcmp(argv[1], "convert") == 0) return calib_convert(argc, argv);
  if (strcmp(argv[1], "response") == 0) return calib_response(argc, argv);
  if (strcmp(argv[1], "intrinsics") == 0) return calib_intrinsics(argc, argv);
  if (strcmp(argv[1], "probe") == 0) return calib_probe(argc, argv);
  if (strcmp(argv[1], "material") == 0) return calib_material(argc, argv);
  return ar_cli_usage_error("calib", "unknown action '%s' (intrinsics, response, probe, material, convert)", argv[1]);
}
