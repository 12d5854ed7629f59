/* arlux info DIR: what a session holds. */
#include "cli.h"

#include "arcapture.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const ar_command ar_cmd_info = {
    "info", "summary of a recorded session (streams, frames, duration, rates, exposures, gaps)",
    "usage: arlux info [--json] SESSION_DIR\n\n"
    "Prints per stream: device, size, pixel format, readable frames, duration, measured rate,\n"
    "exposures, sequence and time gaps. Damaged index lines are skipped (see 'arlux check').\n"
    "  --json   one JSON object with a 'streams' array (name, frames, ...)\n",
    cmd_info};

static cJSON *stream_json(const ar_stream_summary *s) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "name", s->info.name);
  cJSON_AddStringToObject(o, "device", s->info.device);
  cJSON_AddNumberToObject(o, "width_px", s->info.width);
  cJSON_AddNumberToObject(o, "height_px", s->info.height);
  cJSON_AddStringToObject(o, "pixel_format", s->info.pixel_format);
  cJSON_AddNumberToObject(o, "fps_nominal", s->info.fps);
  cJSON_AddNumberToObject(o, "frames", s->frames);
  cJSON_AddNumberToObject(o, "skipped_lines", s->skipped);
  cJSON_AddNumberToObject(o, "duration_s", s->duration_s);
  cJSON_AddNumberToObject(o, "rate_hz", s->rate_hz);
  cJSON_AddNumberToObject(o, "bytes", (double)s->bytes);
  cJSON_AddNumberToObject(o, "exposure_min_us", (double)s->exposure_min_us);
  cJSON_AddNumberToObject(o, "exposure_max_us", (double)s->exposure_max_us);
  cJSON *ex = cJSON_AddArrayToObject(o, "exposures_us");
  for (int i = 0; i < s->distinct_exposures; i++)
    cJSON_AddItemToArray(ex, cJSON_CreateNumber((double)s->exposures_us[i]));
  cJSON_AddNumberToObject(o, "brackets", s->brackets);
  cJSON_AddNumberToObject(o, "sequence_gaps", s->sequence_gaps);
  cJSON_AddNumberToObject(o, "frames_missing", (double)s->frames_missing);
  cJSON_AddNumberToObject(o, "time_gaps", s->time_gaps);
  return o;
}

static void print_json(const ar_session_summary *sum) {
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "session", sum->session.dir);
  char version[16];
  snprintf(version, sizeof version, "%d.%d", sum->session.version_major, sum->session.version_minor);
  cJSON_AddStringToObject(root, "version", version);
  cJSON_AddStringToObject(root, "producer", sum->session.producer);
  cJSON_AddBoolToObject(root, "closed", sum->session.closed);
  cJSON_AddNumberToObject(root, "events", sum->events);
  cJSON *arr = cJSON_AddArrayToObject(root, "streams");
  for (int i = 0; i < sum->n_streams; i++) cJSON_AddItemToArray(arr, stream_json(&sum->streams[i]));
  ar_cli_print_json(root);
}

static void print_text(const ar_session_summary *sum) {
  const ar_session *s = &sum->session;
  printf("session   %s (format %d.%d%s)\n", s->dir, s->version_major, s->version_minor,
         s->closed ? ", closed cleanly" : ", NOT closed cleanly");
  if (s->producer[0]) printf("producer  %s\n", s->producer);
  if (s->notes[0]) printf("notes     %s\n", s->notes);
  printf("events    %d\n", sum->events);
  for (int i = 0; i < sum->n_streams; i++) {
    const ar_stream_summary *t = &sum->streams[i];
    printf("\nstream %s: %s, %dx%d %s, nominal %.3g fps\n", t->info.name, t->info.device,
           t->info.width, t->info.height, t->info.pixel_format, t->info.fps);
    printf("  frames     %d readable%s", t->frames, t->skipped ? "" : "\n");
    if (t->skipped) printf(", %d index lines skipped (run 'arlux check')\n", t->skipped);
    printf("  duration   %.3f s, measured %.3f fps, %.2f MB\n", t->duration_s, t->rate_hz,
           (double)t->bytes / 1e6);
    printf("  exposure   %lld..%lld us, %d distinct:", (long long)t->exposure_min_us,
           (long long)t->exposure_max_us, t->distinct_exposures);
    for (int k = 0; k < t->distinct_exposures; k++) printf(" %lld", (long long)t->exposures_us[k]);
    printf("\n  brackets   %d\n", t->brackets);
    printf("  gaps       %d in sequence (%lld frames missing), %d in time (> 1.5 periods)\n",
           t->sequence_gaps, (long long)t->frames_missing, t->time_gaps);
  }
}

int cmd_info(int argc, char **argv) {
  bool json;
  const char *dir;
  int status = ar_cli_session_args(&ar_cmd_info, argc, argv, &dir, &json);
  if (status >= 0) return status;
  if ((status = ar_cli_require_session("info", dir)) >= 0) return status;
  ar_session_summary *sum = malloc(sizeof *sum);
  if (!sum) return ar_cli_fail("info", "out of memory");
  int rc = ar_session_summarize(dir, sum);
  if (rc) {
    free(sum);
    return ar_cli_fail("info", "%s: cannot be read as a session: %s", dir, ar_strerror(rc));
  }
  if (json) print_json(sum);
  else print_text(sum);
  free(sum);
  return EXIT_OK;
}
