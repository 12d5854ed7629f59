/* arlux import: a user's video or photos become a session (docs/recording-format.md), with the
 * calibration and board copied in, so that check, track, replay and calib material take it like a
 * recording. JPEG photos are kept byte for byte as MJPG frames, PNG photos as they are; a video's
 * frames are decoded (FFmpeg's libraries) and stored losslessly as PNG at their presentation times.
 * The exposure is unknown and written as 0 (the index's "unknown"). */
#include "cli.h"

#include "arcalib.h"
#include "arcapture.h"
#include "artracking.h"

#include <cJSON.h>
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

const ar_command ar_cmd_import = {
    "import", "a video or photos of your own become a session",
    "usage: arlux import SOURCE... --out SESSION [--calib CAM.yaml] [--board FILE] [--fps N]\n"
    "                    [--response CSV] [--probe IMAGE:SECONDS ... --probe-calib CAM.yaml\n"
    "                    [--probe-pose FILE] [--probe-response CSV]] [--json]\n\n"
    "SOURCE: one video file (whatever FFmpeg's libraries read: MP4/MOV with H.264 or HEVC from a\n"
    "phone, MKV, WebM, MJPEG AVI), or JPEG/PNG image files in order, or one folder of them (taken in\n"
    "natural order: frame2 before frame10). The session's scene stream holds the frames: JPEG photos\n"
    "byte for byte (MJPG), PNG photos as they are, a video's frames decoded and stored as PNG (lossless)\n"
    "at the video's own presentation times. The exposure is unknown and written as 0. The manifest\n"
    "names the source.\n"
    "  --out SESSION    the new session (must not exist, or be empty)\n"
    "  --calib CAM.yaml the scene camera's calibration (OpenCV, ROS or Kalibr YAML), for the frames'\n"
    "                   size; copied in as calib/scene.yaml (OpenCV). Without it track and replay need\n"
    "                   --calib (`arlux calib intrinsics` makes one from the same footage)\n"
    "  --board FILE     the board seen in the footage (docs/tracking.md); copied in as board.yaml\n"
    "  --fps N          photos' frame rate (default 30); a video keeps its own times\n"
    "  --response CSV   the scene camera's response curve (`arlux calib response`), copied in\n"
    "  --probe IMAGE:SECONDS  one exposure of the room's light probe (a fisheye photo; JPEG or PNG;\n"
    "                   seconds as 1/250 or 0.004), once per exposure: 2 to 8 of them, all of one size\n"
    "                   and kind, each exposure different, become the probe stream's one bracket,\n"
    "                   taken before the first scene frame (a still room: it lights every frame)\n"
    "  --probe-calib CAM.yaml  the probe's calibration (needed with --probe); calib/probe.yaml\n"
    "  --probe-pose FILE the probe's pose on the board (`arlux calib probe`); calib/probe_pose.yaml\n"
    "  --probe-response CSV  the probe's response curve; calib/response_probe.csv\n"
    "  --json           the summary as JSON on stdout\n",
    cmd_import};

#define IMPORT_MAX_IMAGES 100000
#define AR_IMPORT_FIRST_T_NS 1000000000LL /* the session's start: frames follow at their own times */
#define PROBE_STEP_NS 1000000LL           /* the probe's bracket: its frames 1 ms apart, before the scene's */

typedef struct import_args {
  const char *out, *calib, *board, *response;
  const char *probe_calib, *probe_pose, *probe_response;
  double fps;
  bool json;
  char **sources;
  int n_sources;
  char *probe[AR_BRACKET_MAX];
  int n_probe;
} import_args;

/* --probe IMAGE:SECONDS, once per exposure. */
static int add_probe_arg(import_args *a, char *arg) {
  if (a->n_probe == AR_BRACKET_MAX) return ar_cli_usage_error("import", "more than %d --probe exposures", AR_BRACKET_MAX);
  a->probe[a->n_probe++] = arg;
  return -1;
}

static int parse(int argc, char **argv, import_args *a) {
  *a = (import_args){.fps = 30};
  a->sources = calloc((size_t)argc, sizeof *a->sources);
  if (!a->sources) return ar_cli_fail("import", "out of memory");
  for (int i = 1; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(&ar_cmd_import, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    if (strcmp(s, "--json") == 0) a->json = true;
    else if (s[0] == '-' && s[1] && i + 1 >= argc) return ar_cli_usage_error("import", "%s needs a value", s);
    else if (strcmp(s, "--out") == 0) a->out = argv[++i];
    else if (strcmp(s, "--calib") == 0) a->calib = argv[++i];
    else if (strcmp(s, "--board") == 0) a->board = argv[++i];
    else if (strcmp(s, "--response") == 0) a->response = argv[++i];
    else if (strcmp(s, "--probe-calib") == 0) a->probe_calib = argv[++i];
    else if (strcmp(s, "--probe-pose") == 0) a->probe_pose = argv[++i];
    else if (strcmp(s, "--probe-response") == 0) a->probe_response = argv[++i];
    else if (strcmp(s, "--probe") == 0) {
      int rc = add_probe_arg(a, argv[++i]);
      if (rc >= 0) return rc;
    } else if (strcmp(s, "--fps") == 0) {
      char *end;
      a->fps = strtod(argv[++i], &end);
      if (*end || !(a->fps >= 0.01 && a->fps <= 10000)) return ar_cli_usage_error("import", "--fps '%s' is not a rate in 0.01..10000", argv[i]);
    } else if (s[0] == '-' && s[1]) return ar_cli_usage_error("import", "unknown option '%s'", s);
    else a->sources[a->n_sources++] = argv[i];
  }
  if (!a->out) return ar_cli_usage_error("import", "--out SESSION is needed");
  if (a->n_sources == 0) return ar_cli_usage_error("import", "no SOURCE given (a video, images, or a folder of them)");
  if (a->n_probe == 1) return ar_cli_usage_error("import", "one --probe exposure: a bracket needs 2 to %d", AR_BRACKET_MAX);
  if (a->n_probe && !a->probe_calib) return ar_cli_usage_error("import", "--probe needs --probe-calib CAM.yaml (the probe's fisheye calibration)");
  if (!a->n_probe && (a->probe_calib || a->probe_pose || a->probe_response))
    return ar_cli_usage_error("import", "--probe-calib, --probe-pose and --probe-response go with --probe IMAGE:SECONDS");
  return -1;
}

/* >>what the sources are ------------------------------------------------------------------- */

enum image_kind { NOT_IMAGE, IMAGE_JPEG, IMAGE_PNG };

/* JPEG or PNG by the file's first bytes; NOT_IMAGE for anything else (or an unreadable file). */
static enum image_kind image_kind_of(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NOT_IMAGE;
  unsigned char head[8] = {0};
  size_t got = fread(head, 1, sizeof head, f);
  fclose(f);
  if (got >= 3 && head[0] == 0xff && head[1] == 0xd8 && head[2] == 0xff) return IMAGE_JPEG;
  static const unsigned char png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (got == 8 && memcmp(head, png, 8) == 0) return IMAGE_PNG;
  return NOT_IMAGE;
}

static bool has_image_extension(const char *name) {
  const char *dot = strrchr(name, '.');
  return dot && (!strcasecmp(dot, ".jpg") || !strcasecmp(dot, ".jpeg") || !strcasecmp(dot, ".png"));
}

/* Natural order: runs of digits compare as numbers ("frame2" before "frame10"), the rest bytewise. */
static int natural_compare(const char *a, const char *b) {
  while (*a && *b) {
    if (*a >= '0' && *a <= '9' && *b >= '0' && *b <= '9') {
      while (*a == '0') a++;
      while (*b == '0') b++;
      size_t da = strspn(a, "0123456789"), db = strspn(b, "0123456789");
      if (da != db) return da < db ? -1 : 1;
      int c = strncmp(a, b, da);
      if (c) return c;
      a += da, b += db;
    } else {
      if (*a != *b) return (unsigned char)*a < (unsigned char)*b ? -1 : 1;
      a++, b++;
    }
  }
  return *a ? 1 : *b ? -1 : 0;
}

static int natural_compare_ptr(const void *x, const void *y) {
  return natural_compare(*(char *const *)x, *(char *const *)y);
}

typedef struct path_list {
  char **paths;
  int n;
} path_list;

static void path_list_free(path_list *l) {
  for (int i = 0; i < l->n; i++) free(l->paths[i]);
  free(l->paths);
  *l = (path_list){0};
}

/* Appends a copy of path. */
static int path_list_add(path_list *l, int *cap, const char *dir, const char *name) {
  if (l->n == IMPORT_MAX_IMAGES) return ar_cli_fail("import", "%s: more than %d images", dir, IMPORT_MAX_IMAGES);
  if (l->n == *cap) {
    *cap = *cap ? 2 * *cap : 256;
    char **grown = realloc(l->paths, sizeof *grown * (size_t)*cap);
    if (!grown) return ar_cli_fail("import", "out of memory");
    l->paths = grown;
  }
  size_t len = strlen(dir) + strlen(name) + 2;
  if (!(l->paths[l->n] = malloc(len))) return ar_cli_fail("import", "out of memory");
  snprintf(l->paths[l->n++], len, "%s/%s", dir, name);
  return -1;
}

/* The image files of a folder (by extension), in natural order. */
static int list_folder(const char *dir, path_list *out) {
  DIR *d = opendir(dir);
  if (!d) return ar_cli_fail("import", "%s: the folder cannot be read (%s)", dir, strerror(errno));
  struct dirent *e;
  int cap = 0, status = -1;
  while (status < 0 && (e = readdir(d)))
    if (e->d_name[0] != '.' && has_image_extension(e->d_name)) status = path_list_add(out, &cap, dir, e->d_name);
  closedir(d);
  if (status < 0 && out->n == 0) status = ar_cli_fail("import", "%s: no JPEG or PNG image in the folder", dir);
  if (status < 0) qsort(out->paths, (size_t)out->n, sizeof *out->paths, natural_compare_ptr);
  return status;
}

static bool is_folder(const char *path) {
  struct stat st;
  return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

/* >>the session ---------------------------------------------------------------------------- */

/* A file copied into the session as it is, once read and checked. */
typedef struct side_file {
  const char *from, *to; /* the user's path; the session's */
  uint8_t *bytes;
  size_t size;
} side_file;

/* The probe's bracket: its photos' bytes and exposures, checked before anything is written. */
typedef struct probe_bracket {
  int n, width, height;
  enum image_kind kind;
  uint8_t *bytes[AR_BRACKET_MAX];
  size_t size[AR_BRACKET_MAX];
  int64_t exposure_us[AR_BRACKET_MAX];
  ar_camera cam;
} probe_bracket;

typedef struct import_state {
  const import_args *a;
  ar_session_writer *w;
  ar_camera cam;
  bool have_cam;
  ar_board board;
  bool have_board;
  side_file copies[3]; /* the responses and the probe's pose */
  int n_copies;
  probe_bracket probe;
  char source_note[AR_PATH_MAX + 128];
  int frames, width, height;
  const char *pixel_format;
  int64_t last_t_ns, first_t_ns, skipped_times, scene_start_ns;
} import_state;

static void import_state_free(import_state *st) {
  for (int i = 0; i < st->n_copies; i++) free(st->copies[i].bytes);
  for (int i = 0; i < st->probe.n; i++) free(st->probe.bytes[i]);
}

/* FROM read whole and checked by check (NULL: none) before it goes in as TO. */
static int add_copy(import_state *st, const char *option, const char *from, const char *to, int (*check)(const char *)) {
  side_file *f = &st->copies[st->n_copies];
  if (check && check(from)) return ar_cli_fail("import", "%s %s: not usable (see above)", option, from);
  if (ar_input_read(from, 0, &f->bytes, &f->size)) return ar_cli_fail("import", "%s %s: cannot be read", option, from);
  f->from = from, f->to = to;
  st->n_copies++;
  return -1;
}

static int check_response(const char *path) {
  ar_response r;
  return ar_response_load(path, &r);
}

static int check_probe_pose(const char *path) {
  ar_probe_calib c;
  return ar_probe_calib_read(path, &c);
}

/* One --probe IMAGE:SECONDS: the photo's bytes (one kind and size for all), its exposure in whole
 * microseconds (the index's unit), different from the others'. */
static int read_probe_photo(import_state *st, const char *arg) {
  probe_bracket *b = &st->probe;
  char path[AR_PATH_MAX];
  const char *colon = strrchr(arg, ':');
  double seconds;
  if (!colon || (size_t)(colon - arg) >= sizeof path || !ar_cli_parse_seconds(colon + 1, &seconds))
    return ar_cli_usage_error("import", "--probe '%s' is not IMAGE:SECONDS with seconds > 0 and at most %d (a decimal or a "
                              "fraction like 1/1024)", arg, AR_CLI_MAX_EXPOSURE_S);
  snprintf(path, sizeof path, "%.*s", (int)(colon - arg), arg);
  int64_t us = llround(seconds * 1e6);
  if (us < 1) return ar_cli_fail("import", "--probe %s: %.3g s is shorter than the index's 1 us", arg, seconds);
  for (int i = 0; i < b->n; i++)
    if (b->exposure_us[i] == us) return ar_cli_fail("import", "--probe %s: the bracket already has an exposure of %lld us", arg, (long long)us);
  enum image_kind kind = image_kind_of(path);
  if (kind == NOT_IMAGE) return ar_cli_fail("import", "--probe %s: not a JPEG or PNG image", path);
  if (b->n > 0 && kind != b->kind) return ar_cli_fail("import", "--probe %s: JPEG and PNG mixed in the probe's bracket", path);
  ar_image img = {0};
  int status = -1;
  if (ar_input_read(path, 0, &b->bytes[b->n], &b->size[b->n])) return ar_cli_fail("import", "--probe %s: cannot be read", path);
  b->exposure_us[b->n++] = us;
  if (ar_cli_decode_image(b->bytes[b->n - 1], b->size[b->n - 1], AR_PIX_RGB8, &img))
    status = ar_cli_fail("import", "--probe %s: %s", path, ar_cli_decode_reason);
  else if (b->n > 1 && (img.width != b->width || img.height != b->height))
    status = ar_cli_fail("import", "--probe %s: %dx%d pixels, the bracket's first is %dx%d", path, img.width, img.height, b->width, b->height);
  b->width = img.width, b->height = img.height, b->kind = kind;
  ar_image_free(&img);
  return status;
}

static int read_probe(import_state *st) {
  const import_args *a = st->a;
  int status = -1;
  for (int i = 0; i < a->n_probe && status < 0; i++) status = read_probe_photo(st, a->probe[i]);
  if (status >= 0) return status;
  if (ar_calib_read(a->probe_calib, &st->probe.cam, NULL))
    return ar_cli_fail("import", "--probe-calib %s: not a usable camera file", a->probe_calib);
  if (st->probe.cam.width != st->probe.width || st->probe.cam.height != st->probe.height)
    return ar_cli_fail("import", "--probe-calib %s: a calibration for %dx%d images; the probe's are %dx%d", a->probe_calib,
                       st->probe.cam.width, st->probe.cam.height, st->probe.width, st->probe.height);
  if (a->probe_pose) status = add_copy(st, "--probe-pose", a->probe_pose, "calib/probe_pose.yaml", check_probe_pose);
  if (status < 0 && a->probe_response)
    status = add_copy(st, "--probe-response", a->probe_response, "calib/response_probe.csv", check_response);
  st->scene_start_ns = AR_IMPORT_FIRST_T_NS + st->probe.n * PROBE_STEP_NS;
  return status;
}

/* The calibration, board, response and probe files, read and checked before anything is written. */
static int read_side_files(import_state *st) {
  if (st->a->calib) {
    if (ar_calib_read(st->a->calib, &st->cam, NULL)) return ar_cli_fail("import", "--calib %s: not a usable camera file", st->a->calib);
    st->have_cam = true;
  }
  if (st->a->board) {
    if (ar_board_load(st->a->board, &st->board)) return ar_cli_fail("import", "--board %s: not a usable board file", st->a->board);
    st->have_board = true;
  }
  st->scene_start_ns = AR_IMPORT_FIRST_T_NS;
  int status = st->a->response ? add_copy(st, "--response", st->a->response, "calib/response_scene.csv", check_response) : -1;
  if (status < 0 && st->a->n_probe) status = read_probe(st);
  return status;
}

/* The manifest's streams: the scene's, and the probe's when there is one. */
static void describe_streams(const import_state *st, ar_session_desc *d, int width, int height, const char *pixel_format,
                             double fps) {
  ar_stream_info *s = &d->streams[d->n_streams++];
  snprintf(s->name, sizeof s->name, "scene");
  snprintf(s->device, sizeof s->device, "import:%.240s", st->a->sources[0]);
  s->width = width, s->height = height, s->fps = fps;
  snprintf(s->pixel_format, sizeof s->pixel_format, "%s", pixel_format);
  if (st->have_cam) snprintf(s->calibration, sizeof s->calibration, "calib/scene.yaml");
  if (!st->probe.n) return;
  s = &d->streams[d->n_streams++];
  snprintf(s->name, sizeof s->name, "probe");
  snprintf(s->device, sizeof s->device, "import:%.240s", st->a->probe[0]);
  s->width = st->probe.width, s->height = st->probe.height, s->fps = 1e9 / PROBE_STEP_NS;
  snprintf(s->pixel_format, sizeof s->pixel_format, "%s", st->probe.kind == IMAGE_JPEG ? "MJPG" : "PNG");
  snprintf(s->calibration, sizeof s->calibration, "calib/probe.yaml");
}

/* board.yaml, the cameras' files (as OpenCV YAML) and the copies. */
static int write_side_files(import_state *st) {
  if (st->have_board) {
    char *yaml = NULL;
    int rc = ar_board_to_yaml(&st->board, &yaml);
    if (!rc) rc = ar_session_writer_file(st->w, "board.yaml", yaml, strlen(yaml));
    free(yaml);
    if (rc) return ar_cli_fail("import", "%s/board.yaml: not written", st->a->out);
  }
  char path[AR_PATH_MAX + 32];
  snprintf(path, sizeof path, "%s/calib", st->a->out);
  if ((st->have_cam || st->probe.n || st->n_copies) && mkdir(path, 0777) && errno != EEXIST)
    return ar_cli_fail("import", "%s: cannot be made (%s)", path, strerror(errno));
  snprintf(path, sizeof path, "%s/calib/scene.yaml", st->a->out);
  if (st->have_cam && ar_calib_write(path, AR_CALIB_OPENCV, &st->cam)) return ar_cli_fail("import", "%s: not written", path);
  snprintf(path, sizeof path, "%s/calib/probe.yaml", st->a->out);
  if (st->probe.n && ar_calib_write(path, AR_CALIB_OPENCV, &st->probe.cam)) return ar_cli_fail("import", "%s: not written", path);
  for (int i = 0; i < st->n_copies; i++)
    if (ar_session_writer_file(st->w, st->copies[i].to, st->copies[i].bytes, st->copies[i].size))
      return ar_cli_fail("import", "%s/%s: not written", st->a->out, st->copies[i].to);
  return -1;
}

/* The probe's photos as one bracket (ids and indices in the index, the `bracket` event the replay
 * fuses it by), 1 ms apart from the session's start, before the first scene frame. */
static int write_probe_bracket(import_state *st) {
  const probe_bracket *b = &st->probe;
  char detail[400];
  int n = snprintf(detail, sizeof detail, "id 0:");
  for (int k = 0; k < b->n; k++) {
    ar_frame_meta m;
    ar_frame_meta_init(&m);
    snprintf(m.stream, sizeof m.stream, "probe");
    m.sequence = (uint64_t)k, m.t_ns = m.driver_t_ns = AR_IMPORT_FIRST_T_NS + k * PROBE_STEP_NS;
    m.exposure_req_us = m.exposure_us = b->exposure_us[k], m.gain = 1, m.bracket_id = 0, m.bracket_index = k;
    if (ar_session_writer_frame(st->w, 1, &m, b->bytes[k], b->size[k], b->kind == IMAGE_JPEG ? "jpg" : "png"))
      return ar_cli_fail("import", "%s: the probe's frame %d not written", st->a->out, k);
    n += snprintf(detail + n, sizeof detail - (size_t)n, " %d@%lld", k, (long long)b->exposure_us[k]);
  }
  if (ar_session_writer_event(st->w, AR_IMPORT_FIRST_T_NS + (b->n - 1) * PROBE_STEP_NS, "probe", "bracket", detail))
    return ar_cli_fail("import", "%s: the events cannot be written", st->a->out);
  return -1;
}

/* The session, once the frames' size and kind are known: the manifest, the side files, the start
 * event, the probe's bracket. */
static int open_session(import_state *st, int width, int height, const char *pixel_format, double fps) {
  if (st->have_cam && (st->cam.width != width || st->cam.height != height))
    return ar_cli_fail("import", "--calib %s: a calibration for %dx%d images; the frames are %dx%d", st->a->calib,
                       st->cam.width, st->cam.height, width, height);
  ar_session_desc d = {.dir = st->a->out, .producer = "arlux " ARLUX_VERSION " import", .notes = st->source_note,
                       .board = st->have_board ? "board.yaml" : NULL, .created_t_ns = AR_IMPORT_FIRST_T_NS};
  describe_streams(st, &d, width, height, pixel_format, fps);
  if (ar_session_writer_create(&st->w, &d)) return ar_cli_fail("import", "%s: the session cannot be made", st->a->out);
  st->width = width, st->height = height, st->pixel_format = pixel_format;
  int status = write_side_files(st);
  if (status < 0 && ar_session_writer_event(st->w, AR_IMPORT_FIRST_T_NS, NULL, "start", st->source_note))
    status = ar_cli_fail("import", "%s: the events cannot be written", st->a->out);
  if (status < 0 && st->probe.n) status = write_probe_bracket(st);
  return status;
}

/* One frame's bytes into the scene stream at t_ns (after the session's start); a time not after the
 * last frame's is passed over and counted. */
static int add_frame(import_state *st, const void *bytes, size_t size, const char *ext, int64_t t_ns) {
  t_ns += st->scene_start_ns;
  if (st->frames > 0 && t_ns <= st->last_t_ns) {
    st->skipped_times++;
    return -1;
  }
  ar_frame_meta m;
  ar_frame_meta_init(&m);
  snprintf(m.stream, sizeof m.stream, "scene");
  m.sequence = (uint64_t)st->frames, m.t_ns = m.driver_t_ns = t_ns;
  if (ar_session_writer_frame(st->w, 0, &m, bytes, size, ext))
    return ar_cli_fail("import", "%s: frame %d not written (see the session's events)", st->a->out, st->frames);
  if (st->frames == 0) st->first_t_ns = t_ns;
  st->frames++, st->last_t_ns = t_ns;
  if (ar_cli_show_progress()) fprintf(stderr, "\rimport: %d frames", st->frames);
  return -1;
}

/* >>photos --------------------------------------------------------------------------------- */

/* One photo: read, decoded once (a damaged or foreign one is refused by name), checked against the
 * first one's size and kind, kept as its bytes. */
static int import_photo(import_state *st, const char *path, enum image_kind first_kind) {
  enum image_kind kind = image_kind_of(path);
  if (kind == NOT_IMAGE) return ar_cli_fail("import", "%s: not a JPEG or PNG image", path);
  if (kind != first_kind)
    return ar_cli_fail("import", "%s: a %s among %s photos (one stream holds one kind; convert them to one)", path,
                       kind == IMAGE_JPEG ? "JPEG" : "PNG", first_kind == IMAGE_JPEG ? "JPEG" : "PNG");
  uint8_t *bytes = NULL;
  size_t size;
  ar_image img = {0};
  int rc = ar_input_read(path, 0, &bytes, &size), status = -1;
  if (rc) status = ar_cli_fail("import", "%s: cannot be read", path);
  else if (ar_cli_decode_image(bytes, size, AR_PIX_RGB8, &img)) status = ar_cli_fail("import", "%s: %s", path, ar_cli_decode_reason);
  if (status < 0 && !st->w)
    status = open_session(st, img.width, img.height, kind == IMAGE_JPEG ? "MJPG" : "PNG", st->a->fps);
  else if (status < 0 && (img.width != st->width || img.height != st->height))
    status = ar_cli_fail("import", "%s: %dx%d pixels among %dx%d frames (frames of different sizes)", path, img.width,
                         img.height, st->width, st->height);
  if (status < 0)
    status = add_frame(st, bytes, size, kind == IMAGE_JPEG ? "jpg" : "png", (int64_t)(st->frames * 1e9 / st->a->fps + 0.5));
  ar_image_free(&img);
  free(bytes);
  return status;
}

static int import_photos(import_state *st, const path_list *photos) {
  snprintf(st->source_note, sizeof st->source_note, "imported from %d photos: %.400s%s", photos->n, photos->paths[0],
           photos->n > 1 ? " ..." : "");
  enum image_kind first = image_kind_of(photos->paths[0]);
  int status = -1;
  for (int i = 0; i < photos->n && status < 0; i++) status = import_photo(st, photos->paths[i], first);
  return status;
}

/* >>a video -------------------------------------------------------------------------------- */

static int import_video(import_state *st, const char *path) {
  ar_video_reader *r;
  if (ar_video_reader_open(&r, path)) return ar_cli_fail("import", "%s: not a video or an image arlux can read", path);
  const ar_video_info *info = ar_video_reader_info(r);
  snprintf(st->source_note, sizeof st->source_note, "imported from %.600s (%s, %s, %dx%d)", path, info->container,
           info->codec, info->width, info->height);
  int status = open_session(st, info->width, info->height, "PNG", info->fps > 0 ? info->fps : 30);
  const ar_image *frame;
  int64_t t_ns;
  int got;
  while (status < 0 && (got = ar_video_reader_next(r, &frame, &t_ns)) == 1) {
    if (t_ns == INT64_MIN) t_ns = (int64_t)(st->frames * 1e9 / (info->fps > 0 ? info->fps : 30) + 0.5);
    uint8_t *png = NULL;
    size_t size;
    if (ar_png_encode(frame, &png, &size)) status = ar_cli_fail("import", "%s: frame %d cannot be stored as PNG", path, st->frames);
    else status = add_frame(st, png, size, "png", t_ns);
    free(png);
  }
  if (status < 0 && got < 0) status = ar_cli_fail("import", "%s: the video stops being readable after %d frames", path, st->frames);
  ar_video_reader_close(r);
  return status;
}

/* >>the command ---------------------------------------------------------------------------- */

static int run_import(import_state *st) {
  const import_args *a = st->a;
  path_list photos = {0};
  int status = read_side_files(st);
  bool folder = a->n_sources == 1 && is_folder(a->sources[0]);
  if (status < 0 && folder) status = list_folder(a->sources[0], &photos);
  if (status < 0 && !folder && image_kind_of(a->sources[0]) != NOT_IMAGE) {
    photos.paths = calloc((size_t)a->n_sources, sizeof *photos.paths);
    for (int i = 0; photos.paths && i < a->n_sources; i++) photos.paths[photos.n++] = strdup(a->sources[i]);
    if (!photos.paths) status = ar_cli_fail("import", "out of memory");
  }
  if (status < 0 && photos.n > 0) status = import_photos(st, &photos);
  else if (status < 0 && a->n_sources > 1)
    status = ar_cli_fail("import", "%s: not a JPEG or PNG image (give one video, or images)", a->sources[0]);
  else if (status < 0) status = import_video(st, a->sources[0]);
  path_list_free(&photos);
  if (ar_cli_show_progress() && st->frames) fputc('\n', stderr);
  if (status < 0 && st->frames == 0) status = ar_cli_fail("import", "%s: no frame in it", a->sources[0]);
  return status;
}

static void print_summary(const import_state *st) {
  double seconds = (double)(st->last_t_ns - st->first_t_ns) * 1e-9;
  if (st->a->json) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "session", st->a->out);
    cJSON_AddStringToObject(o, "source", st->source_note);
    cJSON_AddNumberToObject(o, "frames", st->frames);
    cJSON_AddNumberToObject(o, "width_px", st->width);
    cJSON_AddNumberToObject(o, "height_px", st->height);
    cJSON_AddStringToObject(o, "pixel_format", st->pixel_format);
    cJSON_AddNumberToObject(o, "duration_s", seconds);
    cJSON_AddNumberToObject(o, "repeated_times", (double)st->skipped_times);
    cJSON_AddBoolToObject(o, "calibration", st->have_cam);
    cJSON_AddBoolToObject(o, "board", st->have_board);
    cJSON_AddNumberToObject(o, "probe_exposures", st->probe.n);
    ar_cli_print_json(o);
  } else if (!ar_cli_quiet) {
    printf("%s: %d frame%s of %dx%d (%s) over %.3f s%s%s", st->a->out, st->frames, st->frames == 1 ? "" : "s",
           st->width, st->height, st->pixel_format, seconds, st->have_cam ? ", with its calibration" : ", no calibration",
           st->have_board ? ", with its board" : ", no board");
    if (st->probe.n) printf("; the probe's bracket of %d exposures (%dx%d)", st->probe.n, st->probe.width, st->probe.height);
    printf("%s\n", st->skipped_times ? "; frames whose time repeats an earlier one passed over" : "");
  }
}

int cmd_import(int argc, char **argv) {
  import_args a;
  int status = parse(argc, argv, &a);
  if (status < 0) {
    import_state st = {.a = &a};
    status = run_import(&st);
    if (st.w) { /* closed whatever happened: what was written stays a valid session */
      int rc = ar_session_writer_close(st.w, st.last_t_ns + 1, status < 0 ? "imported" : "import failed");
      if (status < 0 && rc) status = ar_cli_fail("import", "%s: the session cannot be closed", a.out);
    }
    if (status < 0 && st.skipped_times)
      ar_log(AR_LOG_WARN, "%lld frame%s of %s repeated an earlier frame's time and were passed over", (long long)st.skipped_times,
             st.skipped_times == 1 ? "" : "s", a.sources[0]);
    if (status < 0) print_summary(&st), status = EXIT_OK;
    import_state_free(&st);
  }
  free(a.sources);
  return status;
}
