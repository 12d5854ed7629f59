/* arlux hdr: a recorded session's probe brackets, each fused as the live pipeline fuses it (buffers
 * sized once), checked for consistency, optionally written as EXR and fed to the lighting pipeline. */
#include "cli.h"

#include "arcalib.h"
#include "arcapture.h"
#include "arlighting.h"

#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

const ar_command ar_cmd_hdr = {
    "hdr", "fuse a session's recorded probe brackets (and feed them to the lighting)",
    "usage: arlux hdr [--stream NAME] [--response CSV] [--out DIR] [--half] [--lighting] [--calib PROBE.yaml]\n"
    "                 [--preview FILE.png]\n"
    "                 [--json] SESSION\n\n"
    "Replays the brackets the recorder completed (its `bracket` events: each frame with the exposure\n"
    "known to have taken effect) and fuses each one (Debevec-Malik, linear domain, motion rejected) as\n"
    "`arlux record --bracket` does live. For each bracket: the share of valid, saturated, black and\n"
    "moving pixels, the fusion's time, and each exposure's consistency with the result (the median of\n"
    "its X(z)/t over the fused radiance: 1 when its exposure time is right).\n"
    "  --stream NAME  the probe stream (default probe)\n"
    "  --response CSV the probe's inverse response (default: SESSION/calib/response_NAME.csv, else the\n"
    "                 synthetic truth SESSION/truth/response_NAME.csv)\n"
    "  --out DIR      write each fused bracket as DIR/hdr_ID.exr (FLOAT, or HALF with --half)\n"
    "  --preview FILE the last fused bracket tonemapped, pixels clipped in every exposure red, black blue\n"
    "  --lighting     run the lighting pipeline on every fused bracket (SH order 2 of the ambient light\n"
    "                 with the dominant lights taken out, lights with stable ids, appear/vanish events);\n"
    "                 needs the probe's camera file: --calib, else the stream's calibration in SESSION;\n"
    "                 directions in the probe's frame\n"
    "  --json         {\"brackets\": [...], \"fused\", \"skipped\", \"ms_median\", \"ms_max\"}\n",
    cmd_hdr};

typedef struct hdr_args {
  const char *session, *stream, *response, *out, *calib, *preview;
  bool half, lighting, json;
} hdr_args;

static int parse(int argc, char **argv, hdr_args *a) {
  *a = (hdr_args){.stream = "probe"};
  for (int i = 1; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(&ar_cmd_hdr, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    if (strcmp(s, "--json") == 0) a->json = true;
    else if (strcmp(s, "--half") == 0) a->half = true;
    else if (strcmp(s, "--lighting") == 0) a->lighting = true;
    else if (s[0] == '-' && i + 1 >= argc) return ar_cli_usage_error("hdr", "option '%s' needs a value", s);
    else if (strcmp(s, "--stream") == 0) a->stream = argv[++i];
    else if (strcmp(s, "--response") == 0) a->response = argv[++i];
    else if (strcmp(s, "--out") == 0) a->out = argv[++i];
    else if (strcmp(s, "--calib") == 0) a->calib = argv[++i];
    else if (strcmp(s, "--preview") == 0) {
      a->preview = argv[++i];
      int rc = ar_preview_check_name("hdr", a->preview);
      if (rc >= 0) return rc;
    } else if (s[0] == '-') return ar_cli_usage_error("hdr", "unknown option '%s'", s);
    else if (a->session) return ar_cli_usage_error("hdr", "one session at a time ('%s' is extra)", s);
    else a->session = s;
  }
  if (!a->session) return ar_cli_usage_error("hdr", "no session given");
  return -1;
}

/* --response, else the session's calibration, else its synthetic truth. */
static int load_response(const hdr_args *a, ar_response *r) {
  if (a->response) return ar_response_load(a->response, r) ? ar_cli_fail("hdr", "%s: not a usable response", a->response) : -1;
  const char *places[] = {"calib", "truth"};
  for (int k = 0; k < 2; k++) {
    char path[1200];
    snprintf(path, sizeof path, "%s/%s/response_%s.csv", a->session, places[k], a->stream);
    if (access(path, F_OK) != 0) continue;
    if (ar_response_load(path, r)) return ar_cli_fail("hdr", "%s: not a usable response", path);
    if (!ar_cli_quiet) fprintf(stderr, "hdr: response from %s\n", path);
    return -1;
  }
  return ar_cli_fail("hdr", "%s: no response for stream '%s' in calib/ or truth/: give --response CSV", a->session,
                     a->stream);
}

typedef struct lighting_input {
  ar_camera camera;
  ar_lighting *pipeline;
} lighting_input;

static int open_lighting(const hdr_args *a, int width, int height, lighting_input *in) {
  char path[1200];
  const char *file = a->calib;
  if (!file) {
    ar_session s;
    int k = ar_session_open(a->session, &s) ? -1 : ar_session_find_stream(&s, a->stream);
    if (k < 0 || !s.streams[k].calibration[0])
      return ar_cli_fail("hdr", "%s: stream '%s' names no calibration: give --calib PROBE.yaml", a->session, a->stream);
    snprintf(path, sizeof path, "%s/%s", a->session, s.streams[k].calibration);
    file = path;
  }
  if (ar_calib_read(file, &in->camera, NULL)) return ar_cli_fail("hdr", "%s: not a usable camera file", file);
  if (in->camera.width != width || in->camera.height != height)
    return ar_cli_fail("hdr", "%s describes %dx%d but the stream is %dx%d", file, in->camera.width, in->camera.height,
                       width, height);
  ar_lighting_desc d = {.probe = {.camera = &in->camera}, .order = 2, .dering = true};
  if (ar_lighting_create(&in->pipeline, &d)) return ar_cli_fail("hdr", "%s: the lighting pipeline cannot be built", file);
  return -1;
}

static cJSON *lighting_json(const ar_lighting_frame *lf) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddItemToObject(o, "L00", cJSON_CreateDoubleArray(lf->sh.c[0], 3));
  cJSON *lights = cJSON_AddArrayToObject(o, "lights");
  for (int i = 0; i < lf->n_lights; i++) {
    const ar_light *l = &lf->lights[i];
    cJSON *j = cJSON_CreateObject();
    cJSON_AddNumberToObject(j, "id", l->id);
    cJSON_AddItemToObject(j, "direction", cJSON_CreateDoubleArray(l->dir, 3));
    cJSON_AddNumberToObject(j, "share", l->share);
    cJSON_AddItemToArray(lights, j);
  }
  cJSON_AddNumberToObject(o, "appeared", lf->events.appeared);
  cJSON_AddNumberToObject(o, "vanished", lf->events.vanished);
  cJSON_AddBoolToObject(o, "filter_reset", lf->filter_reset);
  cJSON_AddNumberToObject(o, "ms", lf->ms_total);
  return o;
}

static void print_bracket(const ar_bracket *b, const ar_hdr_frame *h, const double *agree, const ar_lighting_frame *lf) {
  long pixels = h->stats.valid + h->stats.saturated + h->stats.black;
  double share = pixels ? 100.0 / (double)pixels : 0;
  printf("bracket %lld:", (long long)b->id);
  for (int i = 0; i < b->count; i++) printf("%s%.0f", i ? "/" : " ", b->seconds[i] * 1e6);
  printf(" us, valid %.1f %%, saturated %.1f %%, black %.1f %%, moving %.1f %%, %.2f ms, consistency", share * (double)h->stats.valid,
         share * (double)h->stats.saturated, share * (double)h->stats.black, share * (double)h->stats.ghost, h->ms);
  for (int i = 0; i < b->count; i++) printf("%s%.3f", i ? "/" : " ", agree[i]);
  if (lf) {
    printf("; L00 %.4g %.4g %.4g, %d light%s", lf->sh.c[0][0], lf->sh.c[0][1], lf->sh.c[0][2], lf->n_lights,
           lf->n_lights == 1 ? "" : "s");
    for (int i = 0; i < lf->events.appeared; i++) printf(", light %d appeared", lf->events.appeared_ids[i]);
    for (int i = 0; i < lf->events.vanished; i++) printf(", light %d vanished", lf->events.vanished_ids[i]);
  }
  printf("\n");
}

static cJSON *bracket_json(const ar_bracket *b, const ar_hdr_frame *h, const double *agree) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "id", (double)b->id);
  cJSON_AddNumberToObject(o, "t_ns", (double)h->t_ns);
  cJSON_AddItemToObject(o, "seconds", cJSON_CreateDoubleArray(b->seconds, b->count));
  cJSON_AddItemToObject(o, "consistency", cJSON_CreateDoubleArray(agree, b->count));
  cJSON_AddNumberToObject(o, "valid", (double)h->stats.valid);
  cJSON_AddNumberToObject(o, "saturated", (double)h->stats.saturated);
  cJSON_AddNumberToObject(o, "black", (double)h->stats.black);
  cJSON_AddNumberToObject(o, "moving", (double)h->stats.ghost);
  cJSON_AddNumberToObject(o, "ms", h->ms);
  return o;
}

static int compare_double(const void *x, const void *y) {
  double a = *(const double *)x, b = *(const double *)y;
  return (a > b) - (a < b);
}

typedef struct run_state {
  ar_bracket_replay *replay;
  ar_hdr_fuser *fuser;
  lighting_input light;
  double *ms;
  int fused, cap;
  cJSON *root, *rows;
} run_state;

/* One bracket: fused, checked, written, lit, reported. -1 to go on, else the exit code. */
static int take(const hdr_args *a, run_state *st, const ar_response *r, const ar_bracket *b, int64_t t_ns) {
  ar_hdr_frame h;
  if (ar_hdr_fuser_fuse(st->fuser, b->images, b->seconds, b->count, b->id, t_ns, &h))
    return ar_cli_fail("hdr", "%s: bracket %lld cannot be fused (see the message above)", a->session, (long long)b->id);
  double agree[AR_BRACKET_MAX];
  ar_hdr_consistency(b->images, b->seconds, b->count, r, h.radiance, h.mask, agree);
  if (a->preview) { /* the last bracket's picture is the one left */
    ar_image picture = {0};
    int rc = ar_preview_radiance(h.radiance, h.mask, &picture);
    if (!rc) rc = ar_preview_write(a->preview, &picture);
    ar_image_free(&picture);
    if (rc) return ar_cli_fail("hdr", "%s: the picture was not made", a->preview);
  }
  if (a->out) {
    char path[1200];
    snprintf(path, sizeof path, "%s/hdr_%06lld.exr", a->out, (long long)b->id);
    if (ar_exr_write(path, h.radiance, a->half)) return ar_cli_fail("hdr", "%s: cannot be written", path);
  }
  ar_lighting_frame lf;
  bool lit = st->light.pipeline && ar_lighting_update(st->light.pipeline, h.radiance, t_ns, &lf) == AR_OK;
  if (st->fused == st->cap) {
    st->cap = st->cap ? 2 * st->cap : 64;
    double *m = realloc(st->ms, sizeof *m * (size_t)st->cap);
    if (!m) return ar_cli_fail("hdr", "out of memory");
    st->ms = m;
  }
  st->ms[st->fused++] = h.ms;
  if (st->rows) {
    cJSON *row = bracket_json(b, &h, agree);
    if (lit) cJSON_AddItemToObject(row, "lighting", lighting_json(&lf));
    cJSON_AddItemToArray(st->rows, row);
  } else if (!ar_cli_quiet) {
    print_bracket(b, &h, agree, lit ? &lf : NULL);
  }
  return -1;
}

static int run(const hdr_args *a, run_state *st) {
  ar_response r;
  int status = load_response(a, &r);
  if (status >= 0) return status;
  if (ar_bracket_replay_open(&st->replay, a->session, a->stream))
    return ar_cli_fail("hdr", "%s: its brackets cannot be replayed (see the message above)", a->session);
  int w, h;
  ar_bracket_replay_size(st->replay, &w, &h);
  if (ar_hdr_fuser_create(&st->fuser, w, h, &r, NULL)) return ar_cli_fail("hdr", "out of memory");
  if (a->lighting && (status = open_lighting(a, w, h, &st->light)) >= 0) return status;
  if (a->out && ar_mkdirs(a->out)) return ar_cli_fail("hdr", "%s: cannot be created", a->out);
  if (a->json) st->root = cJSON_CreateObject(), st->rows = cJSON_AddArrayToObject(st->root, "brackets");
  ar_bracket b;
  int64_t t_ns;
  int got;
  while ((got = ar_bracket_replay_next(st->replay, &b, &t_ns)) == 1)
    if ((status = take(a, st, &r, &b, t_ns)) >= 0) return status;
  if (got < 0) return ar_cli_fail("hdr", "%s: reading stopped: %s", a->session, ar_strerror(got));
  if (st->fused == 0) return ar_cli_fail("hdr", "%s: no bracket could be fused", a->session);
  qsort(st->ms, (size_t)st->fused, sizeof *st->ms, compare_double);
  int skipped = ar_bracket_replay_skipped(st->replay);
  if (st->root) {
    cJSON_AddNumberToObject(st->root, "fused", st->fused);
    cJSON_AddNumberToObject(st->root, "skipped", skipped);
    cJSON_AddNumberToObject(st->root, "ms_median", st->ms[st->fused / 2]);
    cJSON_AddNumberToObject(st->root, "ms_max", st->ms[st->fused - 1]);
    ar_cli_print_json(st->root);
    st->root = NULL;
  } else if (!ar_cli_quiet) {
    printf("%d brackets fused (%d skipped), %.2f ms median, %.2f ms slowest\n", st->fused, skipped,
           st->ms[st->fused / 2], st->ms[st->fused - 1]);
  }
  return EXIT_OK;
}

int cmd_hdr(int argc, char **argv) {
  hdr_args a;
  int status = parse(argc, argv, &a);
  if (status >= 0) return status;
  if ((status = ar_cli_require_session("hdr", a.session)) >= 0) return status;
  run_state st = {0};
  status = run(&a, &st);
  cJSON_Delete(st.root);
  free(st.ms);
  ar_lighting_destroy(st.light.pipeline);
  ar_hdr_fuser_destroy(st.fuser);
  ar_bracket_replay_close(st.replay);
  return status;
}
