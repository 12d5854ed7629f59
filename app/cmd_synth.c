/* arlux synth: write a synthetic session with ground truth. */
#include "cli.h"

#include "artracking.h"

#include "arcapture.h"

#include <cJSON.h>

#include "arsynth.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const ar_command ar_cmd_synth = {
    "synth", "write a synthetic session with ground truth (no camera needed)",
    "usage: arlux synth --out DIR [--preset NAME] [--seed N] [--frames N] [--env FILE]\n"
    "                   [--box] [--box-on-board] [--matte] [--lossless] [--noiseless] [--quality Q] [--probe-latency N]\n"
    "                   [--probe-hold N] [--scene-size WxH] [--distance M] [--scene-fisheye] [--motion-blur S]\n"
    "                   [--scene-is-probe-camera] [--board FILE]\n"
    "                   [--json]\n\n"
    "Renders a table with a printed AprilTag board (tag36h11) seen by a moving scene camera and\n"
    "a fisheye light probe, physically based, and writes it in the recording format with truth/.\n"
    "  --out DIR          the session directory to create\n"
    "  --preset NAME      orbit (default), room, closefar, grazing, static, handheld, uniform, topdown,\n"
    "                     calibration, probe, probe-level, highlight (the room lamp's highlight swept over the table)\n"
    "  --seed N           noise and jitter seed (default 1); the same seed gives the same bytes\n"
    "  --frames N         scene frames, the probe has as many (default 60)\n"
    "  --env FILE         a lat-long .exr or .hdr environment instead of the preset's\n"
    "  --board FILE       the board printed on the table (a board file, `arlux board --save-board`)\n"
    "                     instead of arlux's (6 x 5 tags of 3 cm; the probe preset: 4 x 3 of 5 cm)\n"
    "  --box              a real box (6 x 5 x 8 cm) stands on the table beside the board\n"
    "  --box-on-board     the same box stands on the middle of the printed board\n"
    "  --matte            a tabletop without its specular lobe\n"
    "  --lossless         PNG frames instead of MJPEG\n"
    "  --noiseless        no shot or read noise\n"
    "  --quality Q        MJPEG quality 1..100 (default 90)\n"
    "  --probe-latency N  frames an exposure change lands late, 0..6 (default 2)\n"
    "  --probe-hold N     frames each probe exposure is asked for in a row, 1..100 (default: as the\n"
    "                     recorder's bracketer asks, its brackets written as events; a slow\n"
    "                     bracket to calibrate the response from, `arlux calib response SESSION`)\n"
    "  --scene-size WxH   the scene camera's size (default 640x480; the field of view is kept)\n"
    "  --distance M       static, uniform, topdown, handheld: the camera's distance from the board (m)\n"
    "  --scene-fisheye    the scene camera is a Kannala-Brandt fisheye\n"
    "  --scene-is-probe-camera  the scene camera is the probe's (its 512x512 fisheye): the probe waved\n"
    "                     over the board, to calibrate it from (with --preset calibration)\n"
    "  --motion-blur S    the scene camera's shutter open S of each frame (0..1): its motion during the\n"
    "                     exposure rendered (8 instants averaged; 8 times the render time)\n",
    cmd_synth};

static void show_progress(int done, int total, void *user) {
  (void)user;
  fprintf(stderr, "\rsynth: frame %d/%d", done, total);
  if (done == total) fputc('\n', stderr);
}

static char *join_args(int argc, char **argv) {
  size_t len = 16;
  for (int i = 0; i < argc; i++) len += strlen(argv[i]) + 1;
  char *s = malloc(len);
  if (!s) return NULL;
  strcpy(s, "arlux");
  for (int i = 0; i < argc; i++) strcat(strcat(s, " "), argv[i]);
  return s;
}

/* A session whose probe completed no exposure bracket cannot be lit by `arlux replay` from it: said
 * (a short session ends before the bracketer's first bracket, about 22 frames in). */
static void say_if_unlit(const ar_synth_options *opt) {
  char path[AR_PATH_MAX];
  snprintf(path, sizeof path, "%s/events.csv", opt->out_dir);
  uint8_t *text = NULL;
  size_t size;
  if (ar_input_read(path, 0, &text, &size) == AR_OK && !strstr((const char *)text, ",probe,bracket,"))
    ar_log(AR_LOG_WARN, "%s: its probe completed no exposure bracket in %d frames: `arlux replay` cannot light it "
                        "from the probe (its first bracket needs about 22 frames; or replay it with --env MAP)", opt->out_dir,
           opt->frames > 0 ? opt->frames : 60);
  free(text);
}

static bool known_preset(const char *name) {
  for (int i = 0; ar_synth_preset_names[i]; i++)
    if (strcmp(name, ar_synth_preset_names[i]) == 0) return true;
  return false;
}

/* What was written: the session, its preset and seed, each stream's frames (--json). */
static int print_json(const ar_synth_options *opt) {
  ar_session_summary *sum = calloc(1, sizeof *sum);
  if (!sum || ar_session_summarize(opt->out_dir, sum)) {
    free(sum);
    return ar_cli_fail("synth", "%s: written, but cannot be summarised", opt->out_dir);
  }
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "session", opt->out_dir);
  cJSON_AddStringToObject(o, "preset", opt->preset ? opt->preset : "orbit");
  cJSON_AddNumberToObject(o, "seed", (double)opt->seed);
  cJSON *streams = cJSON_AddObjectToObject(o, "streams");
  for (int i = 0; i < sum->n_streams; i++) {
    cJSON *st = cJSON_AddObjectToObject(streams, sum->streams[i].info.name);
    cJSON_AddNumberToObject(st, "frames", sum->streams[i].frames);
    cJSON_AddNumberToObject(st, "width_px", sum->streams[i].info.width);
    cJSON_AddNumberToObject(st, "height_px", sum->streams[i].info.height);
    cJSON_AddNumberToObject(st, "brackets", sum->streams[i].brackets);
  }
  free(sum);
  ar_cli_print_json(o);
  return EXIT_OK;
}

int cmd_synth(int argc, char **argv) {
  ar_synth_options opt = {.seed = 1, .probe_latency = -1};
  bool json = false;
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    int c = ar_cli_common_flag(&ar_cmd_synth, a);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    bool has_value = i + 1 < argc;
    long v;
    if (strcmp(a, "--json") == 0) json = true;
    else if (strcmp(a, "--lossless") == 0) opt.lossless = true;
    else if (strcmp(a, "--box") == 0) opt.box = true;
    else if (strcmp(a, "--box-on-board") == 0) opt.box_on_board = true;
    else if (strcmp(a, "--matte") == 0) opt.matte = true;
    else if (strcmp(a, "--scene-fisheye") == 0) opt.scene_fisheye = true;
    else if (strcmp(a, "--scene-is-probe-camera") == 0) opt.scene_is_probe_camera = true;
    else if (strcmp(a, "--noiseless") == 0) opt.noiseless = true;
    else if (!has_value && a[0] == '-') return ar_cli_usage_error("synth", "option '%s' needs a value", a);
    else if (strcmp(a, "--out") == 0) opt.out_dir = argv[++i];
    else if (strcmp(a, "--preset") == 0) opt.preset = argv[++i];
    else if (strcmp(a, "--env") == 0) opt.env_file = argv[++i];
    else if (strcmp(a, "--board") == 0) opt.board_file = argv[++i];
    else if (strcmp(a, "--seed") == 0) {
      if (!ar_cli_parse_int(argv[++i], 0, 0x7fffffffL, &v)) return ar_cli_usage_error("synth", "--seed '%s' is not an integer >= 0", argv[i]);
      opt.seed = (uint64_t)v;
    } else if (strcmp(a, "--frames") == 0) {
      if (!ar_cli_parse_int(argv[++i], 1, 100000, &v)) return ar_cli_usage_error("synth", "--frames '%s' is not in 1..100000", argv[i]);
      opt.frames = (int)v;
    } else if (strcmp(a, "--quality") == 0) {
      if (!ar_cli_parse_int(argv[++i], 1, 100, &v)) return ar_cli_usage_error("synth", "--quality '%s' is not in 1..100", argv[i]);
      opt.jpeg_quality = (int)v;
    } else if (strcmp(a, "--distance") == 0) {
      char *end;
      opt.distance = strtod(argv[++i], &end);
      if (*end || !(opt.distance >= 0.1 && opt.distance <= 20)) return ar_cli_usage_error("synth", "--distance '%s' is not in 0.1..20 m", argv[i]);
    } else if (strcmp(a, "--scene-size") == 0) {
      int w = 0, h = 0;
      char extra;
      if (sscanf(argv[++i], "%dx%d%c", &w, &h, &extra) != 2 || w < 64 || h < 48 || w > 8192 || h > 8192)
        return ar_cli_usage_error("synth", "--scene-size '%s' is not WxH (64x48 to 8192x8192)", argv[i]);
      opt.scene_width = w, opt.scene_height = h;
    } else if (strcmp(a, "--probe-latency") == 0) {
      if (!ar_cli_parse_int(argv[++i], 0, 6, &v)) return ar_cli_usage_error("synth", "--probe-latency '%s' is not in 0..6", argv[i]);
      opt.probe_latency = (int)v;
    } else if (strcmp(a, "--motion-blur") == 0) {
      char *end;
      opt.motion_blur = strtod(argv[++i], &end);
      if (*end || !(opt.motion_blur > 0 && opt.motion_blur <= 1))
        return ar_cli_usage_error("synth", "--motion-blur '%s' is not a share of the frame in (0, 1]", argv[i]);
    } else if (strcmp(a, "--probe-hold") == 0) {
      if (!ar_cli_parse_int(argv[++i], 1, 100, &v)) return ar_cli_usage_error("synth", "--probe-hold '%s' is not in 1..100", argv[i]);
      opt.probe_hold = (int)v;
    } else return ar_cli_usage_error("synth", "unknown argument '%s'", a);
  }
  if (!opt.out_dir) return ar_cli_usage_error("synth", "--out DIR is required");
  if (opt.preset && !known_preset(opt.preset))
    return ar_cli_usage_error("synth", "preset '%s' is not known", opt.preset);
  if (opt.distance > 0 && !ar_synth_preset_takes_distance(opt.preset))
    return ar_cli_usage_error("synth", "--distance: preset '%s' moves the camera along its own path (--distance is for static, "
                              "uniform, topdown, handheld)", opt.preset ? opt.preset : "orbit");
  static ar_board board;
  if (opt.board_file && ar_board_load(opt.board_file, &board))
    return ar_cli_fail("synth", "--board %s: not a usable board file", opt.board_file);
  char *cmdline = join_args(argc, argv);
  opt.command_line = cmdline;
  int rc = ar_synth_run(&opt, ar_cli_show_progress() ? show_progress : NULL, NULL);
  free(cmdline);
  if (rc) return ar_cli_fail("synth", "%s: %s", opt.out_dir, ar_strerror(rc));
  say_if_unlit(&opt);
  if (json) return print_json(&opt);
  if (!ar_cli_quiet) fprintf(stderr, "synth: wrote %s\n", opt.out_dir);
  return EXIT_OK;
}
