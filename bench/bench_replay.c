/* The replay's cost: frames per second of the whole pipeline on the bundled session, per stage; the
 * planner against every effect over the whole frame; the differential's second pass; a scene that
 * needs few effects (matte surfaces) with and without the planner. */
#include "arbench.h"
#include "bench_common.h"

#include "arpipeline.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct replay_case {
  const char *name;
  bool planner, with_only, matte;
} replay_case;

static const replay_case cases[] = {
    {"planner (default)", true, false, false},
    {"every effect, whole frame", false, false, false},
    {"planner, L_with alone (no differential)", true, true, false},
    {"matte scene, planner", true, false, true},
    {"matte scene, every effect, whole frame", false, false, true},
};

/* A stage's median ms (the first frame compiles the shaders and sizes the targets: not typical). */
static double stage_mean(const ar_replay_result *r, const char *name) {
  for (int i = 0; i < r->n_stages; i++)
    if (strcmp(r->stages[i].name, name) == 0) return r->stages[i].stats.p50_ms;
  return 0;
}

static int run_case(const replay_case *c, const char *session, ar_scene_desc *scene, bool quick, ar_replay_result *r) {
  ar_scene_desc d = *scene;
  if (c->matte) {
    for (int i = 0; i < d.n_objects; i++) d.objects[i].material.specular = 0;
    d.table_material.specular = 0;
  }
  ar_replay_options o;
  ar_replay_defaults(&o);
  o.session = session, o.planner = c->planner;
  if (quick) o.first = 45, o.last = 52;
  ar_pipeline_desc p = {.effects = ar_scene_options(&d, o.effects), .planner = c->planner, .ao_samples = 64};
  p.effects.with_only = c->with_only;
  ar_board *board = NULL;
  int rc = ar_replay_inputs(session, &d, &p, &board);
  if (!rc) rc = ar_replay_run(&o, &p, r);
  free(board);
  return rc;
}

int ar_bench_replay(const char *source_dir, bool quick, bool json) {
  char session[1200], scene_path[1300];
  snprintf(session, sizeof session, "%s/recordings/room-orbit", source_dir);
  snprintf(scene_path, sizeof scene_path, "%s/scene.yaml", session);
  ar_scene_desc *scene = calloc(1, sizeof *scene);
  ar_gl_headless *gl = NULL;
  if (!scene || ar_scene_load(scene_path, scene) || ar_gl_headless_create(&gl)) {
    free(scene);
    ar_gl_headless_destroy(gl);
    fprintf(stderr, "bench replay: the bundled session's scene or a headless GL context is missing\n");
    return 1;
  }
  bench_out b;
  bench_begin(&b, "replay", json);
  cJSON_AddStringToObject(b.root, "gl", ar_gl_describe());
  cJSON_AddStringToObject(b.root, "session", "recordings/room-orbit (640x480 scene, 512x512 probe)");
  if (!json) printf("GL: %s; the bundled session, %s\n%-42s %6s %8s %8s %8s %8s %8s\n", ar_gl_describe(),
                    quick ? "frames 45..52" : "every frame", "case", "fps", "render", "compose", "pose", "hdr", "vs default");
  if (!json) printf("(stages: median ms per frame; fps over the whole replay)\n");
  double base_fps = 0;
  int rc = 0;
  for (size_t i = 0; i < sizeof cases / sizeof cases[0] && !rc; i++) {
    ar_replay_result r;
    rc = run_case(&cases[i], session, scene, quick, &r);
    if (rc) break;
    double fps = r.seconds > 0 ? r.frames / r.seconds : 0;
    if (i == 0) base_fps = fps;
    cJSON *row = cJSON_CreateObject();
    cJSON_AddStringToObject(row, "case", cases[i].name);
    cJSON_AddNumberToObject(row, "frames", r.frames);
    cJSON_AddNumberToObject(row, "fps", fps);
    static const char *stages[] = {"decode", "hdr", "lighting", "pose", "plan", "render", "composite"};
    for (int s = 0; s < 7; s++) {
      char key[32];
      snprintf(key, sizeof key, "%s_p50_ms", stages[s]);
      cJSON_AddNumberToObject(row, key, stage_mean(&r, stages[s]));
    }
    cJSON_AddNumberToObject(row, "time_vs_default", fps > 0 ? base_fps / fps : 0);
    char text[256];
    snprintf(text, sizeof text, "%-42s %6.2f %8.1f %8.1f %8.1f %8.1f %7.2fx", cases[i].name, fps, stage_mean(&r, "render"),
             stage_mean(&r, "composite"), stage_mean(&r, "pose"), stage_mean(&r, "hdr"), fps > 0 ? base_fps / fps : 0);
    bench_row(&b, row, text);
    ar_problem_list_free(&r.problems);
  }
  ar_gl_headless_destroy(gl);
  free(scene);
  int end = bench_end(&b);
  return rc ? 1 : end;
}
