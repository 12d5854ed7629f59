/* Helpers every subcommand uses: usage errors, failures, common flags, progress. */
#include "cli.h"

#include "arcapture.h"
#include "arcore.h"
#include "arlighting.h"

#include <cJSON.h>

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

bool ar_cli_quiet;

/* >>one error line ------------------------------------------------------------------------------- */

/* The main thread's last error is held, and joined to the command's failure line when one follows
 * (one line that says what failed and why, not two); otherwise it is printed at the next message or
 * at exit. Messages of other threads (the live run's capture) are printed at once. */
static pthread_mutex_t held_lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_t main_thread;
static char held[1024];
static int printed; /* messages printed so far: what "see the messages above" may point at */

/* A held error that no failure line followed did not stop the command: it is said as a warning (a
 * command that succeeds prints no "error"). */
static void flush_held_locked(void) {
  if (held[0]) fprintf(stderr, "arlux: warning: %s\n", held), printed++;
  held[0] = 0;
}

static void flush_held(void) {
  pthread_mutex_lock(&held_lock);
  flush_held_locked();
  pthread_mutex_unlock(&held_lock);
}

static void on_log(enum ar_log_level level, const char *message, void *user) {
  (void)user;
  static const char *const names[] = {"error", "warning", "info", "debug"};
  pthread_mutex_lock(&held_lock);
  flush_held_locked();
  if (level == AR_LOG_ERROR && pthread_equal(pthread_self(), main_thread)) snprintf(held, sizeof held, "%s", message);
  else fprintf(stderr, "arlux: %s: %s\n", level >= AR_LOG_ERROR && level <= AR_LOG_DEBUG ? names[level] : "log", message), printed++;
  pthread_mutex_unlock(&held_lock);
}

void ar_cli_messages_begin(void) {
  main_thread = pthread_self();
  ar_log_set_hook(on_log, NULL);
  atexit(flush_held);
}

int ar_cli_usage_error(const char *cmd, const char *fmt, ...) {
  flush_held();
  va_list ap;
  va_start(ap, fmt);
  fprintf(stderr, "arlux %s: ", cmd);
  vfprintf(stderr, fmt, ap);
  va_end(ap);
  fprintf(stderr, " (try 'arlux %s --help')\n", cmd);
  return EXIT_USAGE;
}

int ar_cli_fail(const char *cmd, const char *fmt, ...) {
  char what[1024];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(what, sizeof what, fmt, ap);
  va_end(ap);
  pthread_mutex_lock(&held_lock);
  static const char *const pointers[] = {" (see above)", " (see the message above)", " (see the messages above)"};
  bool see = false;
  for (int i = 0; i < 3; i++) {
    char *at = strstr(what, pointers[i]);
    if (at) memmove(at, at + strlen(pointers[i]), strlen(at + strlen(pointers[i])) + 1), see = true;
  }
  /* what failed: why; the path once ("x.exr: cannot be read: x.exr: no such file" reads as "x.exr:
   * cannot be read: no such file") */
  const char *why = held, *colon = strstr(what, ": ");
  if (colon && strncmp(held, what, (size_t)(colon - what) + 2) == 0 && held[colon - what + 2]) why = held + (colon - what) + 2;
  if (held[0]) fprintf(stderr, "arlux %s: %s: %s\n", cmd, what, why);
  else fprintf(stderr, "arlux %s: %s%s\n", cmd, what, see && printed ? " (see the messages above)" : "");
  held[0] = 0;
  pthread_mutex_unlock(&held_lock);
  return EXIT_FAILURE_INPUT;
}

bool ar_cli_show_progress(void) { return !ar_cli_quiet && isatty(STDERR_FILENO); }

int ar_cli_common_flag(const ar_command *cmd, const char *arg) {
  if (strcmp(arg, "-h") == 0 || strcmp(arg, "--help") == 0) {
    fputs(cmd->usage, stdout);
    return 1;
  }
  if (strcmp(arg, "-v") == 0) {
    ar_log_set_level(ar_log_get_level() < AR_LOG_DEBUG ? ar_log_get_level() + 1 : AR_LOG_DEBUG);
    return 0;
  }
  if (strcmp(arg, "-q") == 0) {
    ar_cli_quiet = true;
    ar_log_set_level(AR_LOG_ERROR);
    return 0;
  }
  return -1;
}

int ar_cli_session_args(const ar_command *cmd, int argc, char **argv, const char **dir, bool *json) {
  *dir = NULL;
  *json = false;
  for (int i = 1; i < argc; i++) {
    int c = ar_cli_common_flag(cmd, argv[i]);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    if (strcmp(argv[i], "--json") == 0) *json = true;
    else if (argv[i][0] == '-') return ar_cli_usage_error(cmd->name, "unknown option '%s'", argv[i]);
    else if (*dir) return ar_cli_usage_error(cmd->name, "one session at a time ('%s' is extra)", argv[i]);
    else *dir = argv[i];
  }
  if (!*dir) return ar_cli_usage_error(cmd->name, "no session directory given");
  return -1;
}

bool ar_cli_parse_int(const char *text, long min, long max, long *out) {
  if (!text || !*text) return false;
  char *end;
  errno = 0;
  long v = strtol(text, &end, 10);
  if (errno || *end || v < min || v > max) return false;
  *out = v;
  return true;
}

void ar_cli_print_json(cJSON *root) {
  ar_json_round_numbers(root);
  char *text = cJSON_Print(root);
  if (text) puts(text);
  free(text);
  cJSON_Delete(root);
}

const char *ar_cli_decode_reason = "";

int ar_cli_decode_image(const void *bytes, size_t size, int format, ar_image *img) {
  bool degraded = false;
  int rc = ar_image_decode(bytes, size, (enum ar_pixel_format)format, img, &degraded);
  if (!rc && degraded) { /* a cut or corrupt JPEG decodes "with warnings" into a part-grey image */
    ar_image_free(img);
    rc = AR_EDECODE;
  }
  ar_cli_decode_reason = !rc ? "" : degraded ? "a damaged JPEG (cut or corrupt: the decoder warned)"
                                             : "not a decodable PNG or JPEG image";
  return rc;
}

int ar_cli_require_session(const char *cmd, const char *path) {
  struct stat st;
  if (stat(path, &st) != 0) return ar_cli_fail(cmd, "%s: no such session (nothing there)", path);
  if (!S_ISDIR(st.st_mode)) return ar_cli_fail(cmd, "%s: a file, not a session (a session is a folder with a session.json)", path);
  if (!ar_cli_is_session(path)) return ar_cli_fail(cmd, "%s: a folder without a session.json: not a session", path);
  return -1;
}

bool ar_cli_is_session(const char *dir) {
  char p[AR_PATH_MAX];
  snprintf(p, sizeof p, "%s/session.json", dir);
  return access(p, R_OK) == 0;
}

/* Exposure seconds as a still camera's EXIF writes them: a decimal ("0.004", "32") or a fraction
 * ("1/1024", "1/2", "30/1"); a number, finite, > 0 and at most an hour (a tripod's long exposure). */
bool ar_cli_parse_seconds(const char *text, double *seconds) {
  char *end;
  errno = 0;
  double v = strtod(text, &end);
  if (end == text || errno) return false;
  if (*end == '/') {
    const char *d = end + 1;
    double den = strtod(d, &end);
    if (end == d || errno || !(den > 0)) return false;
    v /= den;
  }
  if (*end || !isfinite(v) || !(v > 0) || v > AR_CLI_MAX_EXPOSURE_S) return false;
  *seconds = v;
  return true;
}

int ar_cli_read_stills(const char *cmd, char **args, int n, ar_image *images, double *seconds) {
  for (int i = 0; i < n; i++) {
    char *colon = strrchr(args[i], ':');
    if (!colon || !ar_cli_parse_seconds(colon + 1, &seconds[i]))
      return ar_cli_usage_error(cmd, "'%s' is not IMAGE:SECONDS with seconds > 0 and at most %d (a decimal or a fraction like 1/1024)",
                                args[i], AR_CLI_MAX_EXPOSURE_S);
    *colon = 0;
    uint8_t *bytes = NULL;
    size_t size;
    int rc = ar_input_read(args[i], 0, &bytes, &size);
    if (!rc) rc = ar_cli_decode_image(bytes, size, AR_PIX_RGB8, &images[i]);
    free(bytes);
    if (rc) return ar_cli_fail(cmd, "%s: %s", args[i], rc == AR_EDECODE ? ar_cli_decode_reason : "cannot be read");
  }
  return -1;
}

/* A frame number: decimal digits only (no sign, no hex, no "nan"), at most 100000000; len characters of s. */
static bool parse_frame_number(const char *s, size_t len, long *out) {
  if (len == 0 || len > 9) return false;
  long v = 0;
  for (size_t i = 0; i < len; i++) {
    if (s[i] < '0' || s[i] > '9') return false;
    v = 10 * v + (s[i] - '0');
  }
  *out = v;
  return v <= 100000000;
}

int ar_cli_parse_frames(const char *s, int *first, int *last) {
  const char *colon = strchr(s, ':');
  if (!colon) return -1;
  long a = 0, b = -1;
  if (colon != s && !parse_frame_number(s, (size_t)(colon - s), &a)) return -1;
  if (colon[1] && (!parse_frame_number(colon + 1, strlen(colon + 1), &b) || b < a)) return -1;
  *first = (int)a, *last = (int)b;
  return 0;
}

int ar_cli_env_option(const char *cmd, int argc, char **argv, int *i, ar_cli_env *env) {
  const char *s = argv[*i];
  bool format = strcmp(s, "--env-format") == 0, rotate = strcmp(s, "--env-rotate") == 0, scale = strcmp(s, "--env-scale") == 0;
  if (!format && !rotate && !scale) return 0;
  if (*i + 1 >= argc) return ar_cli_usage_error(cmd, "%s needs a value", s);
  const char *v = argv[++*i];
  char *end;
  if (format) {
    enum ar_env_format f;
    if (!ar_env_format_parse(v, &f)) return ar_cli_usage_error(cmd, "--env-format '%s' is not latlong, angular or mirror-ball", v);
    env->format = f;
  } else if (rotate) {
    env->rotate_deg = strtod(v, &end);
    if (*end || end == v || !isfinite(env->rotate_deg) || fabs(env->rotate_deg) > 360)
      return ar_cli_usage_error(cmd, "--env-rotate '%s' is not degrees in -360..360", v);
  } else {
    env->scale = strtod(v, &end);
    if (*end || end == v || !(env->scale > 0 && env->scale < 1e12)) return ar_cli_usage_error(cmd, "--env-scale '%s' is not a number > 0", v);
  }
  return 1;
}

int ar_cli_check_texels(const char *cmd, const char *path, const ar_image *map) {
  long bad = 0, dark = 0, all = (long)map->width * map->height;
  int channels = map->format == AR_PIX_RGBAF ? 4 : 3;
  for (int y = 0; y < map->height; y++) {
    const float *row = ar_image_at(map, 0, y);
    for (int x = 0; x < map->width; x++) {
      const float *t = row + channels * x;
      bool finite = isfinite(t[0]) && isfinite(t[1]) && isfinite(t[2]);
      bad += !finite, dark += finite && !(t[0] > 0 || t[1] > 0 || t[2] > 0);
    }
  }
  if (bad == all) return ar_cli_fail(cmd, "%s: every one of its %ld texels is NaN or Inf: there is no light in it", path, all);
  if (bad) ar_log(AR_LOG_WARN, "%s: %ld of %ld texels (%.2g %%) are NaN or Inf: left out", path, bad, all, 100.0 * bad / all);
  if (bad + dark == all)
    ar_log(AR_LOG_WARN, "%s: black: no texel holds any light, so nothing lights the scene (the objects come out black)", path);
  return -1;
}

int ar_cli_paper_albedo(const char *cmd, const char *text, double *albedo) {
  char *end;
  *albedo = strtod(text, &end);
  if (*end || end == text || !(*albedo > 0.05 && *albedo <= 1))
    return ar_cli_usage_error(cmd, "--paper-albedo '%s' is not in 0.05..1", text);
  return -1;
}

int ar_cli_read_env(const char *cmd, const char *path, const ar_cli_env *env, ar_image *latlong) {
  ar_image raw = {0};
  memset(latlong, 0, sizeof *latlong);
  if (ar_hdr_image_read(path, &raw)) return ar_cli_fail(cmd, "%s: cannot be read as an HDR map", path);
  int texels = ar_cli_check_texels(cmd, path, &raw);
  if (texels >= 0) {
    ar_image_free(&raw);
    return texels;
  }
  enum ar_env_format f;
  int status = -1;
  double scale = env->scale > 0 ? env->scale : 1;
  bool as_is = env->format != AR_ENV_ANGULAR && env->format != AR_ENV_MIRROR_BALL && raw.width == 2 * raw.height &&
               env->rotate_deg == 0 && scale == 1;
  if (as_is) return *latlong = raw, -1; /* a lat-long map as it is: no resampling */
  if (ar_env_format_check(raw.width, raw.height, (enum ar_env_format)env->format, &f))
    status = ar_cli_fail(cmd, "%s: not an environment map of that shape", path);
  else if (ar_env_to_latlong(&raw, f, env->rotate_deg, scale, latlong))
    status = ar_cli_fail(cmd, "%s: cannot be turned into a lat-long map", path);
  ar_image_free(&raw);
  return status;
}
