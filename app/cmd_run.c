/* arlux run: the live cameras through the pipeline into a window, with keys for the effects, the
 * overlays, screenshots and recording. */
#include "cli.h"

#include "arpipeline.h"
#include "run_overlays.h"
#include "window.h"

#include <cJSON.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>


const ar_command ar_cmd_run = {
    "run", "the live cameras in a window, the virtual objects lit by the room's light",
    "usage: arlux run --scene-cam DEV [--probe-cam DEV | --probe-session S | --env MAP] --scene FILE\n"
    "                 [--calib-dir DIR] [--board FILE] [--record DIR] [--every-frame] [--adaptive]\n"
    "                 [--on-unplug go-on|exit] [--fps F] [--frames N] [--shots DIR] [--save-window DIR]\n"
    "                 [--scene-exposure US] [--table-material FILE] [--trace FILE.jsonl]\n"
    "                 [--overlays LIST] [--no-planner] [--shadows none|hard|pcf|pcss] [--json]\n\n"
    "The pipeline of `arlux replay` on the live cameras, in a window (GLFW; a desktop or xvfb-run).\n"
    "A capture thread per camera, a processing thread, the window on the main thread; the probe\n"
    "(--probe-cam, a fisheye camera) is bracketed and fused every bracket; without one, a recorded\n"
    "session's probe (--probe-session: its brackets as recorded, looping, with its probe calibration)\n"
    "or a lat-long HDR map (--env) lights the scene. DIR (default calib) holds scene.yaml, probe.yaml,\n"
    "probe_pose.yaml and the responses, as a session's calib/ (docs/calibration.md).\n"
    "  --record DIR     record both cameras from the start (a session; `arlux replay DIR --scene FILE`)\n"
    "  --scene-exposure US  the scene camera's manual exposure (default: its exposure at the start,\n"
    "                   fixed: the composite's radiometry needs it known)\n"
    "  --table-material FILE  the real table's material from `arlux calib material`\n"
    "  --every-frame    process every frame in order (the window then shows what the replay of the\n"
    "                   recording gives); default: the newest frame, older ones dropped (least latency)\n"
    "  --on-unplug      go-on (default: the window says so, the other camera goes on) or exit\n"
    "  --frames N       stop after N frames shown\n"
    "  --shots DIR      where screenshots go (default: .)\n"
    "  --save-window DIR  every frame shown, read back from the window, as DIR/frame_NNNNNN.png\n"
    "  --overlays LIST  shown at the start, of tags,probe,sphere,planner,stats,problems (default\n"
    "                   stats,problems; none: the composite alone)\n"
    "Keys: h the key list, v the view, t tags, l probe and lights, o lit sphere, p planner, m stats,\n"
    "b problems,"
    " 1 shadows, 2 AO, 3 specular, 4 planner, f freeze lighting, c screenshot, r record, q quit.\n"
    "At the end: frames shown, fps, the latency from capture to display (p50, p95), stage times.\n",
    cmd_run};

typedef struct run_args {
  ar_live_desc live;
  const char *scene_file, *calib_dir, *board_file, *env, *shots, *save_window, *trace, *table_material;
  int frames;
  bool planner, json;
  ar_render_options effects;
  run_overlays overlays;
} run_args;

/* >>arguments ------------------------------------------------------------------------------------ */

static int parse_overlays(const char *list, run_overlays *o) {
  *o = (run_overlays){0};
  char copy[256];
  snprintf(copy, sizeof copy, "%s", list);
  for (char *save = NULL, *w = strtok_r(copy, ",", &save); w; w = strtok_r(NULL, ",", &save)) {
    if (strcmp(w, "tags") == 0) o->tags = true;
    else if (strcmp(w, "probe") == 0) o->probe = true;
    else if (strcmp(w, "sphere") == 0) o->sphere = true;
    else if (strcmp(w, "planner") == 0) o->planner = true;
    else if (strcmp(w, "stats") == 0) o->stats = true;
    else if (strcmp(w, "problems") == 0) o->problems = true;
    else if (strcmp(w, "none") != 0) return ar_cli_usage_error("run", "--overlays: '%s' is none of tags, probe, sphere, planner, stats, problems", w);
  }
  return -1;
}

static bool takes_value(const char *s) {
  static const char *const valued[] = {"--scene-cam", "--probe-cam", "--probe-session", "--scene", "--calib-dir", "--board", "--env",
                                       "--record", "--on-unplug", "--fps", "--frames", "--shots", "--save-window",
                                       "--trace", "--overlays", "--shadows", "--scene-exposure", "--table-material", NULL};
  for (int i = 0; valued[i]; i++)
    if (strcmp(s, valued[i]) == 0) return true;
  return false;
}

static int parse_value(run_args *a, const char *s, const char *v) {
  long n;
  if (strcmp(s, "--scene-cam") == 0) a->live.scene_device = v;
  else if (strcmp(s, "--probe-cam") == 0) a->live.probe_device = v;
  else if (strcmp(s, "--probe-session") == 0) a->live.probe_session = v;
  else if (strcmp(s, "--scene") == 0) a->scene_file = v;
  else if (strcmp(s, "--calib-dir") == 0) a->calib_dir = v;
  else if (strcmp(s, "--board") == 0) a->board_file = v;
  else if (strcmp(s, "--env") == 0) a->env = v;
  else if (strcmp(s, "--table-material") == 0) a->table_material = v;
  else if (strcmp(s, "--record") == 0) a->live.record_dir = v;
  else if (strcmp(s, "--shots") == 0) a->shots = v;
  else if (strcmp(s, "--save-window") == 0) a->save_window = v;
  else if (strcmp(s, "--trace") == 0) a->trace = v;
  else if (strcmp(s, "--overlays") == 0) return parse_overlays(v, &a->overlays);
  else if (strcmp(s, "--on-unplug") == 0) {
    if (strcmp(v, "go-on") && strcmp(v, "exit")) return ar_cli_usage_error("run", "--on-unplug is go-on or exit");
    a->live.exit_on_unplug = v[0] == 'e';
  } else if (strcmp(s, "--frames") == 0) {
    if (!ar_cli_parse_int(v, 1, 100000000, &n)) return ar_cli_usage_error("run", "--frames '%s' is not a count", v);
    a->frames = (int)n;
  } else if (strcmp(s, "--fps") == 0) {
    char *end;
    a->live.fps = strtod(v, &end);
    if (*end || !(a->live.fps > 0 && a->live.fps <= 1000)) return ar_cli_usage_error("run", "--fps '%s' is not a rate", v);
  } else if (strcmp(s, "--scene-exposure") == 0) {
    if (!ar_cli_parse_int(v, 1, 10000000, &n)) return ar_cli_usage_error("run", "--scene-exposure '%s' is not microseconds", v);
    a->live.scene_exposure_us = n;
  } else if (strcmp(s, "--shadows") == 0) {
    static const char *names[] = {"none", "hard", "pcf", "pcss"};
    int k = 0;
    while (k < 4 && strcmp(v, names[k])) k++;
    if (k == 4) return ar_cli_usage_error("run", "--shadows is none, hard, pcf or pcss");
    a->effects.shadows = (ar_shadow_filter)k;
  }
  return -1;
}

static int parse(int argc, char **argv, run_args *a) {
  ar_replay_options defaults;
  ar_replay_defaults(&defaults);
  a->effects = defaults.effects, a->planner = true, a->calib_dir = "calib", a->shots = ".";
  a->overlays = (run_overlays){.stats = true, .problems = true};
  for (int i = 1; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(&ar_cmd_run, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    int rc = -1;
    if (strcmp(s, "--json") == 0) a->json = true;
    else if (strcmp(s, "--every-frame") == 0) a->live.every_frame = true;
    else if (strcmp(s, "--adaptive") == 0) a->live.adaptive = true;
    else if (strcmp(s, "--no-planner") == 0) a->planner = false;
    else if (!takes_value(s)) return ar_cli_usage_error("run", "unknown option '%s'", s);
    else if (i + 1 >= argc) return ar_cli_usage_error("run", "%s needs a value", s);
    else rc = parse_value(a, s, argv[++i]);
    if (rc >= 0) return rc;
  }
  if (!a->live.scene_device) return ar_cli_usage_error("run", "--scene-cam names the scene camera");
  if (!a->scene_file) return ar_cli_usage_error("run", "--scene names the scene file (docs/scene-file.md)");
  int lights = (a->live.probe_device != NULL) + (a->live.probe_session != NULL) + (a->env != NULL);
  if (lights == 0)
    return ar_cli_usage_error("run", "the light comes from a probe camera (--probe-cam), a recorded probe (--probe-session) "
                                     "or an HDR map (--env)");
  if (lights > 1) return ar_cli_usage_error("run", "one of --probe-cam, --probe-session and --env");
  return -1;
}

/* >>the window's state --------------------------------------------------------------------------- */

static volatile sig_atomic_t interrupted;
static void on_signal(int sig) {
  (void)sig;
  interrupted = 1;
}

typedef struct run_state {
  run_args *a;
  const ar_pipeline_desc *pd;
  const ar_board *board;
  ar_live *live;
  ar_window *window;
  ar_live_view view;
  ar_image shown, probe_rgb;
  int64_t probe_rgb_bracket;
  enum run_view view_kind;
  ar_render_options effects;   /* as the user allows them now (before the scene file's overrides) */
  bool planner, frozen, dirty, said_lost;
  char message[AR_PATH_MAX + 64];
  int shots, recordings, shown_frames;
  ar_timing *timing;           /* "latency" (capture to display) and "display" */
  int64_t first_shown_ns, last_shown_ns;
  FILE *trace;
  int rc;
} run_state;

static void say(run_state *s, const char *fmt, const char *arg) {
  snprintf(s->message, sizeof s->message, fmt, arg);
  ar_log(AR_LOG_INFO, "%s", s->message);
  s->dirty = true;
}

static void apply_effects(run_state *s) {
  ar_render_options o = ar_scene_options(s->pd->scene, s->effects);
  ar_live_set_effects(s->live, &o, s->planner);
}

/* A screenshot: the window's picture (PNG) and the composite's linear radiance (EXR, through the
 * scene camera's response at the frame's exposure). */
static void screenshot(run_state *s) {
  if (!s->view.serial) {
    say(s, "%s", "no frame to take yet");
    return;
  }
  char png[AR_PATH_MAX + 48], exr[AR_PATH_MAX + 48];
  if (ar_mkdirs(s->a->shots)) {
    say(s, "screenshot: %s cannot be created", s->a->shots);
    return;
  }
  snprintf(png, sizeof png, "%s/arlux-shot-%03d.png", s->a->shots, ++s->shots);
  snprintf(exr, sizeof exr, "%s/arlux-shot-%03d.exr", s->a->shots, s->shots);
  ar_camera_tone tone;
  ar_image lin = {0};
  int rc = ar_preview_write(png, &s->shown);
  if (!rc) rc = ar_camera_tone_init(&tone, (const double(*)[256])s->pd->scene_response.exposure, s->view.frame.exposure_s);
  if (!rc) rc = ar_image_alloc(&lin, AR_PIX_RGBF, s->view.composite.width, s->view.composite.height);
  for (int y = 0; !rc && y < lin.height; y++)
    for (int x = 0; x < lin.width; x++)
      for (int c = 0; c < 3; c++)
        ((float *)ar_image_at(&lin, x, y))[c] = tone.linear[c][((const uint8_t *)ar_image_at(&s->view.composite, x, y))[c]];
  if (!rc) rc = ar_exr_write(exr, &lin, true);
  ar_image_free(&lin);
  say(s, rc ? "screenshot: %s cannot be written" : "screenshot: %s and .exr", png);
}

/* A name for a recording started by the key: --record's for the first, then DIR-2, DIR-3; without
 * --record, arlux-recording-YYYYmmdd-HHMMSS. */
static void recording_name(run_state *s, char *out, size_t size) {
  s->recordings++;
  if (s->a->live.record_dir && s->recordings == 1) snprintf(out, size, "%s", s->a->live.record_dir);
  else if (s->a->live.record_dir) snprintf(out, size, "%s-%d", s->a->live.record_dir, s->recordings);
  else {
    time_t now = time(NULL);
    struct tm tm;
    localtime_r(&now, &tm);
    strftime(out, size, "arlux-recording-%Y%m%d-%H%M%S", &tm);
  }
}

static void toggle_recording(run_state *s) {
  ar_live_status st;
  ar_live_get_status(s->live, &st);
  if (st.recording) {
    int rc = ar_live_record_stop(s->live, "stopped by the user");
    say(s, rc ? "recording %s closed with an error (see the log)" : "recording %s closed", st.record_dir);
    return;
  }
  char dir[AR_PATH_MAX];
  recording_name(s, dir, sizeof dir);
  say(s, ar_live_record(s->live, dir) ? "recording: %s cannot be made (see the log)" : "recording into %s", dir);
}

static void cycle_shadows(run_state *s) {
  static const ar_shadow_filter next[] = {AR_SHADOW_PCSS, AR_SHADOW_NONE, AR_SHADOW_HARD, AR_SHADOW_PCF};
  s->effects.shadows = next[s->effects.shadows];
  static const char *const names[] = {"off", "hard", "PCF", "PCSS"};
  say(s, "shadows: %s", names[s->effects.shadows]);
  apply_effects(s);
}

/* One key; false to quit. */
static bool on_key(run_state *s, int key) {
  run_overlays *o = &s->a->overlays;
  s->dirty = true;
  switch (key) {
  case 'q': case AR_KEY_ESCAPE: return false;
  case 'h': o->help = !o->help; break;
  case 't': o->tags = !o->tags; break;
  case 'l': o->probe = !o->probe; break;
  case 'o': o->sphere = !o->sphere; break;
  case 'p': o->planner = !o->planner; break;
  case 'm': o->stats = !o->stats; break;
  case 'b': o->problems = !o->problems; break;
  case 'v': s->view_kind = (s->view_kind + 1) % RUN_VIEW_COUNT, say(s, "view: %s", run_view_names[s->view_kind]); break;
  case '1': cycle_shadows(s); break;
  case '2': s->effects.ambient_occlusion = !s->effects.ambient_occlusion, apply_effects(s);
            say(s, "ambient occlusion %s", s->effects.ambient_occlusion ? "on" : "off"); break;
  case '3': s->effects.specular = !s->effects.specular, apply_effects(s);
            say(s, "specular %s", s->effects.specular ? "on" : "off"); break;
  case '4': s->planner = !s->planner, apply_effects(s); say(s, "planner %s", s->planner ? "on" : "off"); break;
  case 'f': s->frozen = !s->frozen, ar_live_freeze_lighting(s->live, s->frozen);
            say(s, "lighting %s", s->frozen ? "frozen" : "live"); break;
  case 'c': screenshot(s); break;
  case 'r': toggle_recording(s); break;
  default: s->dirty = false;
  }
  return true;
}

/* >>showing a frame ------------------------------------------------------------------------------ */

static void save_window(run_state *s) {
  if (!s->a->save_window) return;
  ar_image back = {0};
  char path[AR_PATH_MAX + 48];
  snprintf(path, sizeof path, "%s/frame_%06d.png", s->a->save_window, s->view.frame.index);
  if (ar_window_read(s->window, &back) || ar_preview_write(path, &back)) {
    ar_log(AR_LOG_ERROR, "%s: the window could not be read back and saved (keep the window at the frame's size)", path);
    s->rc = AR_EIO;
  }
  ar_image_free(&back);
}

static void write_trace(run_state *s, int64_t latency_ns) {
  if (!s->trace) return;
  char *line = ar_trace_line(&s->view.frame);
  cJSON *o = line ? cJSON_Parse(line) : NULL;
  if (o) {
    cJSON_AddNumberToObject(o, "latency_ms", (double)latency_ns * 1e-6);
    char *text = cJSON_PrintUnformatted(o);
    if (text) fprintf(s->trace, "%s\n", text), fflush(s->trace); /* a line per frame shown, readable as it comes */
    free(text);
    cJSON_Delete(o);
  }
  free(line);
}

static void facts_of(run_state *s, const ar_live_status *st, run_facts *f) {
  ar_stage_stats lat = {0};
  ar_timing_stats(s->timing, 0, &lat);
  double span = (double)(s->last_shown_ns - s->first_shown_ns) * 1e-9;
  *f = (run_facts){.status = st, .board = s->board, .scene_camera = &s->pd->scene_camera,
                   .probe_camera = s->pd->has_probe ? &s->pd->probe_camera : NULL, .T_board_probe = &s->pd->T_board_probe,
                   .display_fps = span > 0 ? (s->shown_frames - 1) / span : 0, .latency_p50_ms = lat.p50_ms,
                   .latency_p95_ms = lat.p95_ms, .effects = &s->effects, .planner = s->planner, .message = s->message};
}

/* The view with its overlays into the window; the latency of a new frame measured after the swap. */
static bool show(run_state *s, bool new_frame) {
  ar_live_status st;
  ar_live_get_status(s->live, &st);
  run_facts f;
  facts_of(s, &st, &f);
  if (run_compose_view(&s->view, s->view_kind, &s->shown)) return true;
  run_draw_overlays(&s->shown, &s->view, &s->a->overlays, &f, &s->probe_rgb, &s->probe_rgb_bracket);
  bool open = ar_window_show(s->window, &s->shown, NULL);
  if (!new_frame) return open;
  int64_t now = ar_now_ns(), latency = now - s->view.frame.t_ns;
  ar_timing_add(s->timing, "latency", latency);
  if (!s->shown_frames++) s->first_shown_ns = now;
  s->last_shown_ns = now;
  save_window(s);
  write_trace(s, latency);
  return open;
}

static void run_loop(run_state *s) {
  int keys[16];
  for (bool go_on = true; go_on && !interrupted;) {
    ar_live_wait(s->live, s->view.serial, 10);
    bool fresh = ar_live_take(s->live, &s->view) == 1;
    if (fresh || (s->dirty && s->view.serial)) go_on = show(s, fresh), s->dirty = false;
    else ar_window_wait_events(s->window, 0);
    int n = ar_window_keys(s->window, keys, 16);
    for (int i = 0; i < n && go_on; i++) go_on = on_key(s, keys[i]);
    go_on &= !ar_window_closed(s->window) && !(s->a->frames && s->shown_frames >= s->a->frames);
    ar_live_status st;
    ar_live_get_status(s->live, &st);
    if ((st.scene_lost || st.probe_lost) && !s->said_lost) s->said_lost = true, s->dirty = true; /* the banner at once */
    if (st.stopped) {
      ar_log(AR_LOG_ERROR, "the run stops: %s", st.stop_reason);
      s->rc = AR_ENODEV, go_on = false;
    }
  }
}

/* >>set-up and summary --------------------------------------------------------------------------- */

static void print_summary(run_state *s, const ar_live_status *st, const ar_stage_stats *stages, char (*names)[24], int n) {
  ar_stage_stats lat = {0};
  ar_timing_stats(s->timing, 0, &lat);
  double span = (double)(s->last_shown_ns - s->first_shown_ns) * 1e-9, fps = span > 0 ? (s->shown_frames - 1) / span : 0;
  if (s->a->json) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "frames_shown", s->shown_frames);
    cJSON_AddNumberToObject(o, "frames_captured", st->scene_frames);
    cJSON_AddNumberToObject(o, "frames_dropped", (double)st->scene_dropped);
    cJSON_AddNumberToObject(o, "probe_frames", st->probe_frames);
    cJSON_AddNumberToObject(o, "brackets", st->brackets);
    cJSON_AddNumberToObject(o, "brackets_fused", st->brackets_fused);
    cJSON_AddBoolToObject(o, "scene_lost", st->scene_lost);
    cJSON_AddBoolToObject(o, "probe_lost", st->probe_lost);
    cJSON_AddNumberToObject(o, "fps", fps);
    cJSON *l = cJSON_AddObjectToObject(o, "latency_ms");
    cJSON_AddNumberToObject(l, "mean", lat.mean_ms), cJSON_AddNumberToObject(l, "p50", lat.p50_ms);
    cJSON_AddNumberToObject(l, "p95", lat.p95_ms), cJSON_AddNumberToObject(l, "max", lat.max_ms);
    cJSON *t = cJSON_AddObjectToObject(o, "stages_ms");
    for (int i = 0; i < n; i++) {
      cJSON *x = cJSON_AddObjectToObject(t, names[i]);
      cJSON_AddNumberToObject(x, "mean", stages[i].mean_ms), cJSON_AddNumberToObject(x, "p50", stages[i].p50_ms);
      cJSON_AddNumberToObject(x, "p95", stages[i].p95_ms), cJSON_AddNumberToObject(x, "count", (double)stages[i].count);
    }
    ar_cli_print_json(o);
    return;
  }
  if (ar_cli_quiet) return;
  fprintf(stderr, "run: %d frames shown (%.1f fps) of %d captured (%ld dropped for newer ones); %d probe brackets, %d fused\n",
          s->shown_frames, fps, st->scene_frames, st->scene_dropped, st->brackets, st->brackets_fused);
  fprintf(stderr, "  latency from capture to display: p50 %.1f ms, p95 %.1f ms, max %.1f ms\n", lat.p50_ms, lat.p95_ms,
          lat.max_ms);
  fprintf(stderr, "  %-10s %8s %8s %8s %6s\n", "stage", "mean ms", "p50 ms", "p95 ms", "count");
  for (int i = 0; i < n; i++)
    fprintf(stderr, "  %-10s %8.2f %8.2f %8.2f %6llu\n", names[i], stages[i].mean_ms, stages[i].p50_ms, stages[i].p95_ms,
            (unsigned long long)stages[i].count);
}

static int gl_attach(void *context) { return ar_window_context_attach(context); }
static void gl_detach(void *context) { ar_window_context_detach(context); }

static int open_outputs(run_state *s) {
  if (s->a->save_window && ar_mkdirs(s->a->save_window)) return ar_cli_fail("run", "%s: cannot be created", s->a->save_window);
  if (s->a->trace && !(s->trace = fopen(s->a->trace, "w"))) return ar_cli_fail("run", "%s: cannot be created", s->a->trace);
  if (ar_timing_create(&s->timing)) return ar_cli_fail("run", "out of memory");
  return -1;
}

/* The window, the pipeline's context, the live run, the loop, the summary. */
static int run_window(run_state *s, ar_live_desc *ld) {
  const ar_camera *cam = &s->pd->scene_camera;
  if (ar_window_open(&s->window, "arlux run", cam->width, cam->height))
    return ar_cli_fail("run", "no window can be opened: arlux run needs a display (a desktop session, or xvfb-run); "
                              "`arlux replay` works without one");
  int rc = open_outputs(s);
  void *context = rc < 0 ? ar_window_worker_context(s->window) : NULL;
  if (rc < 0 && !context) rc = ar_cli_fail("run", "no OpenGL 4.3 core context for the pipeline on this display");
  ld->gl_attach = gl_attach, ld->gl_detach = gl_detach, ld->gl = context;
  if (rc < 0 && ar_live_start(&s->live, ld, s->pd))
    rc = ar_cli_fail("run", "the cameras or the pipeline could not be started (see above)");
  if (rc < 0) {
    signal(SIGINT, on_signal), signal(SIGTERM, on_signal);
    apply_effects(s);
    run_loop(s);
    ar_live_status st;
    ar_live_get_status(s->live, &st);
    ar_stage_stats stages[AR_STAGE_COUNT];
    char names[AR_STAGE_COUNT][24];
    int n = 0;
    int stopped = ar_live_stop(s->live, stages, names, &n);
    s->live = NULL;
    print_summary(s, &st, stages, names, n);
    if (st.record_dir[0]) fprintf(stderr, "run: the recording is in %s\n", st.record_dir);
    rc = s->rc == AR_ENODEV ? ar_cli_fail("run", "%s", st.stop_reason) : s->rc || stopped ? EXIT_FAILURE_INPUT : EXIT_OK;
  }
  ar_live_stop(s->live, NULL, NULL, NULL);
  ar_window_context_destroy(context);
  ar_window_close(s->window);
  return rc;
}

static int run_with_inputs(run_args *a, ar_scene_desc *scene, const ar_image *env) {
  ar_pipeline_desc pd = {.effects = ar_scene_options(scene, a->effects), .planner = a->planner,
                         .static_env = env->data ? env : NULL};
  ar_board *board = NULL;
  ar_live_files files;
  if (ar_live_inputs(a->calib_dir, a->board_file, a->live.probe_device != NULL, scene, &pd, &board, &files))
    return ar_cli_fail("run", "%s: the calibration is not usable (see above)", a->calib_dir);
  if (a->live.probe_session && ar_probe_inputs_from_session(a->live.probe_session, &pd, &files)) {
    free(board);
    return ar_cli_fail("run", "%s: its probe cannot light the scene (see above)", a->live.probe_session);
  }
  run_state s = {.a = a, .pd = &pd, .board = board, .effects = a->effects, .planner = a->planner, .probe_rgb_bracket = -2};
  a->live.files = &files, a->live.command_line = "arlux run";
  int rc = run_window(&s, &a->live);
  ar_live_view_free(&s.view);
  ar_image_free(&s.shown);
  ar_image_free(&s.probe_rgb);
  ar_timing_destroy(s.timing);
  if (s.trace) fclose(s.trace);
  free(board);
  return rc;
}

int cmd_run(int argc, char **argv) {
  run_args a = {0};
  int rc = parse(argc, argv, &a);
  if (rc >= 0) return rc;
  ar_scene_desc *scene = calloc(1, sizeof *scene);
  ar_image env = {0};
  if (!scene) return ar_cli_fail("run", "out of memory");
  if (ar_scene_load(a.scene_file, scene)) rc = ar_cli_fail("run", "%s: not a usable scene file", a.scene_file);
  else if (a.table_material && ar_material_file_read(a.table_material, &scene->table_material))
    rc = ar_cli_fail("run", "--table-material %s: not a usable material file", a.table_material);
  else if (a.env && ar_cli_read_env("run", a.env, &(ar_cli_env){0}, &env) >= 0) rc = EXIT_FAILURE_INPUT;
  else rc = run_with_inputs(&a, scene, &env);
  ar_image_free(&env);
  free(scene);
  return rc;
}
