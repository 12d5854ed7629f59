/* arlux record: the cameras into a session, the drivers' own bytes kept. */
#include "cli.h"

#include "arcalib.h"
#include "arcapture.h"
#include "artracking.h"

#include <cJSON.h>

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

const ar_command ar_cmd_record = {
    "record", "record the scene camera (and the probe) into a session",
    "usage: arlux record --scene DEV [--probe DEV] --out DIR [--bracket|--adaptive [--response CSV]] [--duration S]\n"
    "                    [--frames N] [--size WxH] [--probe-size WxH] [--fps F] [--calib-dir DIR] [--json]\n\n"
    "Streams the cameras (V4L2, MJPEG) and writes a session (docs/recording-format.md) with the\n"
    "drivers' bytes. DEV is a number (as v4l2-ctl's -d), a path or a /dev/v4l/by-id name. With\n"
    "--bracket the probe cycles through 3 exposures two stops apart (manual exposure needed), and\n"
    "each complete bracket is fused at once (an `hdr` event: valid, saturated, black and moving\n"
    "pixels, the fusion's time) with the probe's inverse response (--response; default gamma 2.2).\n"
    "--adaptive brackets too, but uses the middle exposure alone while it holds the scene, adds a\n"
    "shorter exposure while the shortest clips (a lamp) and a longer one while the longest is black,\n"
    "within the probe's exposure range, and drops them when the scene no longer needs them.\n"
    "Ctrl-C, the end of --duration or --frames, an unplug, a stall or a full disk close the session\n"
    "cleanly; the reason is in events.csv and CLOSED. Progress on stderr when it is a terminal;\n"
    "--json: the counts and the reason on stdout. --calib-dir DIR (default calib, where there is one):\n"
    "its board.yaml, scene.yaml, probe.yaml, probe_pose.yaml and response_*.csv, those it holds, are\n"
    "checked and copied into the session, so that `calib probe`, `track` and `replay` take it whole.\n",
    cmd_record};

static volatile int stop_requested;

static void on_signal(int sig) {
  (void)sig;
  stop_requested = 1;
}

static void show(int scene, int probe, double mbs, void *user) {
  (void)user;
  fprintf(stderr, "\rrecord: %d scene, %d probe frames, %.1f MB/s", scene, probe, mbs);
}

static bool parse_size(const char *text, int *w, int *h) {
  char extra;
  return sscanf(text, "%dx%d%c", w, h, &extra) == 2 && *w >= 16 && *h >= 16 && *w <= 8192 && *h <= 8192;
}

/* Two names of one node (a number, a path, a stable name). */
static bool same_device(const char *a, const char *b) {
  char pa[AR_PATH_MAX], pb[AR_PATH_MAX], ra[AR_PATH_MAX], rb[AR_PATH_MAX];
  ar_v4l2_device_path(a, pa, sizeof pa), ar_v4l2_device_path(b, pb, sizeof pb);
  return strcmp(realpath(pa, ra) ? ra : pa, realpath(pb, rb) ? rb : pb) == 0;
}

static bool is_folder(const char *path) {
  struct stat st;
  return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

/* --calib-dir (or ./calib where it is a folder): its board and camera files usable, before any
 * frame is recorded. -1 when fine. */
static int check_calib_dir(ar_record_desc *d) {
  if (!d->calib_dir && is_folder("calib")) d->calib_dir = "calib";
  if (!d->calib_dir) return -1;
  if (!is_folder(d->calib_dir)) return ar_cli_fail("record", "--calib-dir %s: not a folder", d->calib_dir);
  char path[AR_PATH_MAX + 32];
  ar_board *board = malloc(sizeof *board);
  int status = board ? -1 : ar_cli_fail("record", "out of memory");
  snprintf(path, sizeof path, "%s/board.yaml", d->calib_dir);
  if (status < 0 && access(path, F_OK) == 0 && ar_board_load(path, board)) status = ar_cli_fail("record", "%s: not a usable board file", path);
  free(board);
  static const char *const cameras[] = {"scene.yaml", "probe.yaml"};
  for (int k = 0; k < 2 && status < 0; k++) {
    ar_camera cam;
    snprintf(path, sizeof path, "%s/%s", d->calib_dir, cameras[k]);
    if (access(path, F_OK) == 0 && ar_calib_read(path, &cam, NULL)) status = ar_cli_fail("record", "%s: not a usable camera file", path);
  }
  return status;
}

int cmd_record(int argc, char **argv) {
  ar_record_desc d = {.stop = &stop_requested};
  bool json = false;
  static ar_response response;
  for (int i = 1; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(&ar_cmd_record, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    if (strcmp(s, "--json") == 0) {
      json = true;
      continue;
    }
    if (strcmp(s, "--bracket") == 0 || strcmp(s, "--adaptive") == 0) {
      d.bracket = true, d.adaptive |= s[2] == 'a';
      continue;
    }
    if (i + 1 >= argc) return ar_cli_usage_error("record", "option '%s' needs a value", s);
    const char *v = argv[++i];
    long n;
    char *end;
    if (strcmp(s, "--scene") == 0) d.scene_device = v;
    else if (strcmp(s, "--response") == 0) {
      if (ar_response_load(v, &response)) return ar_cli_fail("record", "%s: not a usable response", v);
      d.response = &response;
    }
    else if (strcmp(s, "--probe") == 0) d.probe_device = v;
    else if (strcmp(s, "--out") == 0) d.out_dir = v;
    else if (strcmp(s, "--calib-dir") == 0) d.calib_dir = v;
    else if (strcmp(s, "--frames") == 0) {
      if (!ar_cli_parse_int(v, 1, 10000000, &n)) return ar_cli_usage_error("record", "--frames '%s' is not a count", v);
      d.max_frames = (int)n;
    } else if (strcmp(s, "--duration") == 0 || strcmp(s, "--fps") == 0) {
      double x = strtod(v, &end);
      if (*end || !(x > 0 && x < 1e7)) return ar_cli_usage_error("record", "%s '%s' is not a positive number", s, v);
      if (s[2] == 'd') d.duration_s = x;
      else d.fps = x;
    } else if (strcmp(s, "--size") == 0) {
      if (!parse_size(v, &d.width, &d.height)) return ar_cli_usage_error("record", "--size '%s' is not WxH", v);
    } else if (strcmp(s, "--probe-size") == 0) {
      if (!parse_size(v, &d.probe_width, &d.probe_height)) return ar_cli_usage_error("record", "--probe-size '%s' is not WxH", v);
    } else return ar_cli_usage_error("record", "unknown option '%s'", s);
  }
  if (!d.scene_device || !d.out_dir) return ar_cli_usage_error("record", "--scene DEV and --out DIR are required");
  if (d.probe_device && same_device(d.probe_device, d.scene_device))
    return ar_cli_usage_error("record", "the scene and the probe are the same device '%s'", d.scene_device);
  if (d.bracket && !d.probe_device) return ar_cli_usage_error("record", "--bracket needs --probe");
  if (d.response && !d.bracket) return ar_cli_usage_error("record", "--response needs --bracket");
  int checked = check_calib_dir(&d);
  if (checked >= 0) return checked;
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  if (ar_cli_show_progress()) d.progress = show;
  d.command_line = "arlux record";
  ar_record_result r;
  int rc = ar_record(&d, &r);
  if (d.progress) fputc('\n', stderr);
  if (rc) return ar_cli_fail("record", "%s: nothing recorded", d.out_dir);
  if (json) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "session", d.out_dir);
    cJSON_AddNumberToObject(o, "scene_frames", r.frames[0]);
    cJSON_AddNumberToObject(o, "probe_frames", r.frames[1]);
    cJSON_AddNumberToObject(o, "brackets", r.brackets);
    cJSON_AddNumberToObject(o, "brackets_fused", r.fused);
    cJSON_AddNumberToObject(o, "fuse_ms_max", r.fuse_ms_max);
    cJSON_AddNumberToObject(o, "frames_dropped_by_drivers", r.drops);
    cJSON_AddNumberToObject(o, "bad_buffers", r.bad);
    cJSON_AddStringToObject(o, "stop_reason", r.reason);
    ar_cli_print_json(o);
  } else if (!ar_cli_quiet)
    fprintf(stderr, "record: %s: %d scene and %d probe frames (%d complete brackets, %d fused, slowest %.2f ms), %d dropped "
                    "by the drivers, %d bad buffers; stopped: %s\n",
            d.out_dir, r.frames[0], r.frames[1], r.brackets, r.fused, r.fuse_ms_max, r.drops, r.bad, r.reason);
  return strncmp(r.reason, "end", 3) == 0 || strcmp(r.reason, "interrupted") == 0 ? EXIT_OK : EXIT_FAILURE_INPUT;
}
