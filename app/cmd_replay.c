/* arlux replay: a recorded session through the whole pipeline, headless: the AR frames, the video,
 * the trace and the stage times. */
#include "cli.h"

#include "arpipeline.h"
#include "window.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const ar_command ar_cmd_replay = {
    "replay", "a recorded session in, the augmented video out (differential rendering)",
    "usage: arlux replay SESSION [--scene FILE] [--out DIR] [--video FILE.mp4] [--frames A:B] [--format png|exr]\n"
    "                    [--trace FILE.jsonl] [--contact-sheet FILE.png] [--env MAP [--env-format F]\n"
    "                    [--env-rotate DEG] [--env-scale K]] [--table-material FILE]\n"
    "                    [--no-planner] [--additive] [--no-glossy] [--poses FILE] [--pose-filter adaptive|none]\n"
    "                    [--paper-albedo A] [--sh-order L] [--msaa N] [--ao-samples N] [--shadows none|hard|pcf|pcss]\n"
    "                    [--no-ao] [--diffuse transfer|ao] [--no-specular] [--window] [--json]\n\n"
    "Each scene frame of SESSION, in time order, goes through the pipeline the live run uses: decode,\n"
    "the probe's latest fused bracket (HDR, SH, dominant lights), the board's pose, the effect planner,\n"
    "the virtual objects of the scene file drawn with and without (GL, headless), and the differential\n"
    "composite (on the real surfaces L_orig L_with / L_without: the paper's L_orig + L_with - L_without\n"
    "with each pixel's own albedo, as the frame shows it; L_with on the objects; through the lens's\n"
    "distortion and the camera's response). Pixels outside the influence region stay the camera's.\n"
    "  --scene FILE     the scene file (default SESSION/scene.yaml; docs/scene-file.md)\n"
    "  --out DIR        write every composite as DIR/frame_NNNNNN.png (or .exr: linear radiance, half)\n"
    "  --video FILE     an H.264 MP4 at the session's timestamps\n"
    "  --frames A:B     scene frames A..B only (0-based, inclusive; A: or :B open)\n"
    "  --trace FILE     one JSON object per frame: pose, tracking, SH, lights, the planner's decisions\n"
    "                   with reasons, stage times (docs/trace-format.md)\n"
    "  --contact-sheet FILE  four composites beside their originals, one PNG\n"
    "  --env MAP        light with an HDR map instead of the probe: lat-long (2:1), or with --env-format\n"
    "                   angular or mirror-ball a square light probe (its up the zenith, its view\n"
    "                   direction azimuth 0); --env-rotate DEG turns it about the zenith, --env-scale K\n"
    "                   scales it (where the exposure comes from the paper, the scale is the paper's)\n"
    "  --table-material FILE  the real table's material from `arlux calib material` instead of the\n"
    "                   scene file's\n"
    "  --no-planner     every allowed effect on every frame, over the whole frame (for comparison)\n"
    "  --poses FILE     T_cam_board per frame instead of tracking the board (CSV: timestamp, sequence,\n"
    "                   r00..r22, tx, ty, tz; SESSION/truth/scene_poses.csv of a synthetic session)\n"
    "  --paper-albedo A the board's paper albedo (default 0.85, office paper): where the index has no\n"
    "                   exposure (imported footage), the camera's exposure and white balance are taken\n"
    "                   from the paper, lit by the estimated light; elsewhere a check\n"
    "  --pose-filter F  adaptive (default: smooths a still camera, follows a moving one within 0.1 px of\n"
    "                   the board; docs/tracking.md) or none (each frame's own pose)\n"
    "  --no-glossy      the ambient specular from the SH alone (default: glossy maps of the probe's\n"
    "                   ambient, refiltered each bracket, where the SH cannot resolve a material's lobe)\n"
    "  --additive       the paper's L_orig + L_with - L_without, one albedo per real surface (a shadow\n"
    "                   on a printed board is then too faint on paper and clipped on ink)\n"
    "  --sh-order L     the lighting's SH order, the most the planner may use (default 4, as render and run)\n"
    "  --shadows F      the dominant lights' shadows on the table and the objects: pcss (default: a\n"
    "                   penumbra that widens with the distance to the caster, as the light's size makes\n"
    "                   it), pcf (a fixed 5x5 filter), hard, or none; the scene file's effects may set it\n"
    "  --msaa N         samples per pixel on the objects' edges, 1..16 (default 4)\n"
    "  --ao-samples N   rays per vertex of the ambient-occlusion bake (default 64; baked once per mesh\n"
    "                   and cached under $XDG_CACHE_HOME/arlux)\n"
    "  --no-ao          no ambient occlusion (the objects lit by the whole sky; no contact darkening)\n"
    "  --no-specular    the objects and the table without their specular lobes\n"
    "  --diffuse MODEL  transfer (default: the sky each point sees, one bounce) or ao (SH x AO)\n"
    "  --window         show each composite in a window as it is made (a display is needed; q or Esc\n"
    "                   ends the replay there); `arlux run` is the live counterpart\n"
    "  --json           the summary as JSON on stdout\n"
    "At the end: per stage, mean, p50 and p95 ms, and frames per second. Frames that cannot be read or\n"
    "decoded are named and passed over. The same session replayed twice gives the same frames and video\n"
    "(and the same trace but for its times).\n",
    cmd_replay};

typedef struct replay_args {
  ar_replay_options o;
  const char *env, *table_material;
  bool json, window, additive, no_glossy;
  enum ar_pose_filter pose_filter;
  double paper_albedo;
  ar_cli_env env_opt;
} replay_args;

/* >>--window: the pipeline on a hidden context of the window's display, each composite shown --------- */

typedef struct replay_window {
  ar_window *window;
  void *context;               /* the pipeline's GL 4.3 context */
  volatile int stop;
} replay_window;

static void show_frame(const ar_pipeline_frame *f, void *user) {
  replay_window *rw = user;
  char title[64];
  snprintf(title, sizeof title, "arlux replay: frame %d", f->index);
  bool open = ar_window_show(rw->window, f->composite, title);
  int keys[8], n = ar_window_keys(rw->window, keys, 8);
  for (int i = 0; i < n; i++) open &= keys[i] != 'q' && keys[i] != AR_KEY_ESCAPE;
  if (!open) rw->stop = 1;
  ar_window_context_attach(rw->context); /* the pipeline's context again for the next frame */
}

static int open_window(replay_window *rw, const ar_camera *cam) {
  if (ar_window_open(&rw->window, "arlux replay", cam->width, cam->height))
    return ar_cli_fail("replay", "--window: no window can be opened: it needs a display (a desktop session, or xvfb-run)");
  rw->context = ar_window_worker_context(rw->window);
  if (!rw->context || ar_window_context_attach(rw->context)) return ar_cli_fail("replay", "--window: no OpenGL 4.3 core context");
  return -1;
}

static void close_window(replay_window *rw) {
  if (!rw->window) return;
  if (rw->context) ar_window_context_detach(rw->context);
  ar_window_context_destroy(rw->context);
  ar_window_close(rw->window);
}

static bool takes_value(const char *s) {
  static const char *const valued[] = {"--scene", "--out", "--video", "--trace", "--contact-sheet", "--env", "--format",
                                       "--table-material", "--poses", "--pose-filter", "--paper-albedo",
                                       "--frames", "--shadows", "--sh-order", "--msaa", "--ao-samples", NULL};
  for (int i = 0; valued[i]; i++)
    if (strcmp(s, valued[i]) == 0) return true;
  return false;
}

static int parse(int argc, char **argv, replay_args *a) {
  const ar_command *cmd = &ar_cmd_replay;
  ar_replay_defaults(&a->o);
  for (int i = 1; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(cmd, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    bool v = i + 1 < argc;
    long n;
    if (strcmp(s, "--json") == 0) a->json = true;
    else if (strcmp(s, "--no-planner") == 0) a->o.planner = false;
    else if (strcmp(s, "--no-ao") == 0) a->o.effects.ambient_occlusion = false;
    else if (strcmp(s, "--diffuse") == 0) {
      const char *m = v ? argv[++i] : "";
      if (strcmp(m, "transfer") && strcmp(m, "ao")) return ar_cli_usage_error("replay", "--diffuse is transfer or ao");
      a->o.effects.diffuse = strcmp(m, "ao") == 0 ? AR_DIFFUSE_AO : AR_DIFFUSE_TRANSFER;
    }
    else if (strcmp(s, "--no-specular") == 0) a->o.effects.specular = false;
    else if (strcmp(s, "--window") == 0) a->window = true;
    else if (strcmp(s, "--additive") == 0) a->additive = true;
    else if (strcmp(s, "--no-glossy") == 0) a->no_glossy = true;
    else if ((c = ar_cli_env_option("replay", argc, argv, &i, &a->env_opt)) != 0) {
      if (c > 1) return c;
    } else if (takes_value(s) && !v) return ar_cli_usage_error("replay", "%s needs a value", s);
    else if (strcmp(s, "--scene") == 0) a->o.scene_file = argv[++i];
    else if (strcmp(s, "--paper-albedo") == 0) {
      int rc = ar_cli_paper_albedo("replay", argv[++i], &a->paper_albedo);
      if (rc >= 0) return rc;
    } else if (strcmp(s, "--pose-filter") == 0) {
      if (!ar_pose_filter_parse(argv[++i], &a->pose_filter))
        return ar_cli_usage_error("replay", "--pose-filter '%s' is neither adaptive nor none", argv[i]);
    }
    else if (strcmp(s, "--out") == 0) a->o.out_dir = argv[++i];
    else if (strcmp(s, "--video") == 0) a->o.video = argv[++i];
    else if (strcmp(s, "--trace") == 0) a->o.trace = argv[++i];
    else if (strcmp(s, "--contact-sheet") == 0) {
      a->o.contact_sheet = argv[++i];
      int rc = ar_cli_check_output_name("replay", "--contact-sheet", a->o.contact_sheet, ".png", "a PNG picture");
      if (rc >= 0) return rc;
    }
    else if (strcmp(s, "--env") == 0) a->env = argv[++i];
    else if (strcmp(s, "--table-material") == 0) a->table_material = argv[++i];
    else if (strcmp(s, "--poses") == 0) a->o.poses = argv[++i];
    else if (strcmp(s, "--format") == 0) {
      a->o.format = argv[++i];
      if (strcmp(a->o.format, "png") && strcmp(a->o.format, "exr")) return ar_cli_usage_error("replay", "--format is png or exr");
    } else if (strcmp(s, "--frames") == 0) {
      if (ar_cli_parse_frames(argv[++i], &a->o.first, &a->o.last)) return ar_cli_usage_error("replay", "--frames takes A:B with 0 <= A <= B");
    } else if (strcmp(s, "--shadows") == 0) {
      static const char *names[] = {"none", "hard", "pcf", "pcss"};
      int k = 0;
      while (k < 4 && strcmp(argv[i + 1], names[k])) k++;
      if (k == 4) return ar_cli_usage_error("replay", "--shadows is none, hard, pcf or pcss");
      a->o.effects.shadows = (ar_shadow_filter)k, i++;
    } else if (strcmp(s, "--sh-order") == 0 || strcmp(s, "--msaa") == 0 || strcmp(s, "--ao-samples") == 0) {
      bool order = s[2] == 's', msaa = s[2] == 'm';
      if (!ar_cli_parse_int(argv[++i], 1, order ? 8 : msaa ? 16 : 65536, &n))
        return ar_cli_usage_error("replay", "%s takes a whole number in 1..%d", s, order ? 8 : msaa ? 16 : 65536);
      if (order) a->o.effects.sh_order = a->o.sh_order = (int)n;
      else if (msaa) a->o.msaa = (int)n;
      else a->o.ao_samples = (int)n;
    } else if (s[0] == '-') return ar_cli_usage_error("replay", "unknown option '%s'", s);
    else if (a->o.session) return ar_cli_usage_error("replay", "one session at a time ('%s' is extra)", s);
    else a->o.session = s;
  }
  if (!a->o.session) return ar_cli_usage_error("replay", "no session given");
  if (a->o.video && (strlen(a->o.video) < 4 || strcmp(a->o.video + strlen(a->o.video) - 4, ".mp4")))
    return ar_cli_usage_error("replay", "--video writes MP4: the name must end in .mp4");
  if (a->o.video) return ar_cli_check_output_name("replay", "--video", a->o.video, ".mp4", "an H.264 MP4 video");
  return -1;
}

static void progress(int done, int total, void *user) {
  (void)user;
  if (!ar_cli_show_progress() || total <= 0) return;
  int width = 40, filled = done * width / total;
  fprintf(stderr, "\rreplay [%.*s%*s] %d/%d", filled, "########################################", width - filled, "", done, total);
  if (done == total) fputc('\n', stderr);
}

static void print_summary(const replay_args *a, const ar_replay_result *r) {
  double fps = r->seconds > 0 ? r->frames / r->seconds : 0;
  if (a->json) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "frames", r->frames);
    cJSON_AddNumberToObject(o, "damaged", r->damaged);
    cJSON_AddNumberToObject(o, "brackets", r->brackets);
    cJSON_AddNumberToObject(o, "without_pose", r->without_pose);
    cJSON_AddNumberToObject(o, "without_lighting", r->without_lighting);
    cJSON_AddNumberToObject(o, "clamped", (double)r->clamped);
    cJSON_AddNumberToObject(o, "seconds", r->seconds);
    cJSON_AddNumberToObject(o, "fps", fps);
    cJSON_AddNumberToObject(o, "ao_ms", r->ao_ms);
    cJSON *st = cJSON_AddObjectToObject(o, "stages_ms");
    for (int i = 0; i < r->n_stages; i++) {
      cJSON *s = cJSON_AddObjectToObject(st, r->stages[i].name);
      cJSON_AddNumberToObject(s, "mean", r->stages[i].stats.mean_ms);
      cJSON_AddNumberToObject(s, "p50", r->stages[i].stats.p50_ms);
      cJSON_AddNumberToObject(s, "p95", r->stages[i].stats.p95_ms);
      cJSON_AddNumberToObject(s, "count", (double)r->stages[i].stats.count);
    }
    ar_cli_print_json(o);
    return;
  }
  if (ar_cli_quiet) return;
  fprintf(stderr, "replay: %d frames in %.2f s (%.1f fps), %d probe brackets fused; %d frames without a pose, %d "
                  "without lighting, %d damaged; %ld negative values clamped\n",
          r->frames, r->seconds, fps, r->brackets, r->without_pose, r->without_lighting, r->damaged, r->clamped);
  fprintf(stderr, "  %-10s %8s %8s %8s %6s\n", "stage", "mean ms", "p50 ms", "p95 ms", "count");
  for (int i = 0; i < r->n_stages; i++)
    fprintf(stderr, "  %-10s %8.2f %8.2f %8.2f %6llu\n", r->stages[i].name, r->stages[i].stats.mean_ms,
            r->stages[i].stats.p50_ms, r->stages[i].stats.p95_ms, (unsigned long long)r->stages[i].stats.count);
}

static int run(replay_args *a, ar_scene_desc *scene) {
  int missing = ar_cli_require_session("replay", a->o.session);
  if (missing >= 0) return missing;
  char scene_path[1200];
  if (!a->o.scene_file) snprintf(scene_path, sizeof scene_path, "%s/scene.yaml", a->o.session), a->o.scene_file = scene_path;
  if (ar_scene_load(a->o.scene_file, scene)) return ar_cli_fail("replay", "%s: not a usable scene file", a->o.scene_file);
  if (a->table_material && ar_material_file_read(a->table_material, &scene->table_material))
    return ar_cli_fail("replay", "--table-material %s: not a usable material file", a->table_material);
  ar_image env = {0};
  int env_status = a->env ? ar_cli_read_env("replay", a->env, &a->env_opt, &env) : -1;
  if (env_status >= 0) return env_status;
  ar_pipeline_desc d = {.effects = ar_scene_options(scene, a->o.effects), .planner = a->o.planner,
                        .sh_order = a->o.sh_order, .msaa = a->o.msaa, .ao_samples = a->o.ao_samples,
                        .static_env = env.data ? &env : NULL,
                        .differential = a->additive ? AR_DIFFERENTIAL_ADDITIVE : AR_DIFFERENTIAL_RATIO,
                        .no_glossy = a->no_glossy, .pose_filter = a->pose_filter,
                        .paper_albedo = a->paper_albedo};
  ar_board *board = NULL;
  int rc = EXIT_OK;
  if (ar_replay_inputs(a->o.session, scene, &d, &board)) {
    rc = ar_cli_fail("replay", "%s: the session's calibrations are not usable (see above)", a->o.session);
  } else {
    ar_gl_headless *gl = NULL;
    ar_replay_result r = {0};
    replay_window rw = {0};
    a->o.progress = progress;
    if (a->window) a->o.on_frame = show_frame, a->o.user = &rw, a->o.stop = &rw.stop;
    int window_rc = a->window ? open_window(&rw, &d.scene_camera) : -1;
    if (window_rc >= 0) rc = window_rc;
    else if (!a->window && ar_gl_headless_create(&gl)) rc = ar_cli_fail("replay", "no headless OpenGL 4.3 context");
    else if (ar_replay_run(&a->o, &d, &r)) rc = ar_cli_fail("replay", "%s: the replay stopped (see above)", a->o.session);
    else {
      for (int i = 0; i < r.problems.count; i++)
        fprintf(stderr, "replay: %s: %s: %s\n", a->o.session, r.problems.items[i].where, r.problems.items[i].what);
      print_summary(a, &r);
      if (scene->n_objects > 0 && r.frames > 0 && r.without_lighting == r.frames) /* nothing was lit: no success */
        rc = ar_cli_fail("replay", "%s: no frame could be lit (%d probe bracket%s fused): give --env MAP, or record the probe "
                         "with brackets", a->o.session, r.brackets, r.brackets == 1 ? "" : "s");
    }
    ar_problem_list_free(&r.problems);
    ar_gl_headless_destroy(gl);
    if (a->window) close_window(&rw);
  }
  free(board);
  ar_image_free(&env);
  return rc;
}

int cmd_replay(int argc, char **argv) {
  replay_args a = {0};
  int rc = parse(argc, argv, &a);
  if (rc >= 0) return rc;
  ar_scene_desc *scene = calloc(1, sizeof *scene);
  if (!scene) return ar_cli_fail("replay", "out of memory");
  rc = run(&a, scene);
  free(scene);
  return rc;
}
