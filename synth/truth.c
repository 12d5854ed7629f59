/* The truth of a synthetic session: world.json, true cameras and responses, per-frame poses,
 * exposures, SH coefficients and lights; and the side files a real session has (board,
 * calibration). */
#include "synth_internal.h"

#include "arcapture.h"

#include <cJSON.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int text_printf(text_buf *b, const char *fmt, ...) {
  for (;;) {
    va_list ap;
    va_start(ap, fmt);
    size_t room = b->cap - b->len;
    int n = vsnprintf(b->data ? b->data + b->len : NULL, b->data ? room : 0, fmt, ap);
    va_end(ap);
    if (n < 0) return AR_EFORMAT;
    if (b->data && (size_t)n < room) {
      b->len += (size_t)n;
      return AR_OK;
    }
    size_t cap = b->cap ? 2 * b->cap : 4096;
    while (cap < b->len + (size_t)n + 1) cap *= 2;
    char *d = realloc(b->data, cap);
    if (!d) return AR_ENOMEM;
    b->data = d;
    b->cap = cap;
  }
}

void truth_scene_row(text_buf *b, int64_t t_ns, uint64_t seq, const ar_pose *T) {
  text_printf(b, "%lld,%llu", (long long)t_ns, (unsigned long long)seq);
  for (int i = 0; i < 9; i++) text_printf(b, ",%.17g", T->R[i]);
  for (int i = 0; i < 3; i++) text_printf(b, ",%.17g", T->t[i]);
  text_printf(b, "\n");
}

void truth_probe_rows(text_buf *frames, text_buf *sh, text_buf *lights, const world *w, int state,
                      int64_t t_ns, uint64_t seq, int64_t exposure_us) {
  const env_state *st = &w->env.states[state];
  text_printf(frames, "%lld,%llu,%lld,%d\n", (long long)t_ns, (unsigned long long)seq,
              (long long)exposure_us, state);
  text_printf(sh, "%lld,%llu", (long long)t_ns, (unsigned long long)seq);
  for (int i = 0; i < 9; i++)
    for (int c = 0; c < 3; c++) text_printf(sh, ",%.9g", st->sh.c[i][c]);
  text_printf(sh, "\n");
  for (int k = 0; k < st->n_lights; k++) {
    const synth_light *l = &st->lights[k];
    text_printf(lights, "%lld,%llu,%d,%.9f,%.9f,%.9f,%.9g,%.9g,%.9g,%.9g\n", (long long)t_ns,
                (unsigned long long)seq, k, l->dir[0], l->dir[1], l->dir[2], l->solid_angle,
                l->radiance[0], l->radiance[1], l->radiance[2]);
  }
}

static cJSON *numbers(const double *v, int n) { return cJSON_CreateDoubleArray(v, n); }

static cJSON *sensor_json(const sensor *s) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "response", "value = 255 * min(1, X / x_sat)^(1 / gamma), X = radiance * seconds");
  cJSON_AddItemToObject(o, "x_sat", numbers(s->x_sat, 3));
  cJSON_AddItemToObject(o, "gamma", numbers(s->gamma, 3));
  cJSON_AddNumberToObject(o, "full_well_electrons", s->full_well);
  cJSON_AddNumberToObject(o, "read_noise_electrons", s->read_noise);
  return o;
}

static cJSON *world_json(const world *w, const char *preset, uint64_t seed, bool noiseless) {
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "preset", preset);
  cJSON_AddNumberToObject(root, "seed", (double)seed);
  cJSON_AddBoolToObject(root, "noise", !noiseless);
  cJSON *table = cJSON_AddObjectToObject(root, "tabletop");
  cJSON_AddStringToObject(table, "brdf", "phong: rho_d / pi + rho_s (n + 2) / (2 pi) cos^n(gamma)");
  cJSON_AddItemToObject(table, "rho_d", numbers(w->table.rho_d, 3));
  cJSON_AddNumberToObject(table, "rho_s", w->table.rho_s);
  cJSON_AddNumberToObject(table, "n", w->table.n);
  cJSON *print = cJSON_AddObjectToObject(root, "print");
  cJSON_AddItemToObject(print, "paper_bounds", numbers(w->paper, 4));
  cJSON_AddNumberToObject(print, "paper_albedo", w->paper_albedo);
  cJSON_AddNumberToObject(print, "ink_albedo", w->ink_albedo);
  if (w->box.present) {
    cJSON *b = cJSON_AddObjectToObject(root, "box");
    cJSON_AddItemToObject(b, "min", numbers(w->box.min, 3));
    cJSON_AddItemToObject(b, "max", numbers(w->box.max, 3));
    cJSON_AddItemToObject(b, "albedo", numbers(w->box.albedo, 3));
  }
  cJSON *env = cJSON_AddObjectToObject(root, "environment");
  cJSON_AddStringToObject(env, "kind", w->env.kind);
  if (w->env.source[0]) cJSON_AddStringToObject(env, "source", w->env.source);
  cJSON_AddNumberToObject(env, "states", w->env.n_states);
  cJSON_AddNumberToObject(env, "switch_t_s", w->env.switch_t_s);
  cJSON *E = cJSON_AddArrayToObject(env, "table_irradiance");
  for (int s = 0; s < w->env.n_states; s++)
    cJSON_AddItemToArray(E, numbers(w->env.states[s].table_irradiance, 3));
  cJSON *probe = cJSON_AddObjectToObject(root, "probe");
  cJSON_AddItemToObject(probe, "R_board_probe", numbers(w->T_board_probe.R, 9));
  cJSON_AddItemToObject(probe, "t_board_probe", numbers(w->T_board_probe.t, 3));
  double ex[8];
  for (int i = 0; i < w->n_probe_exposures; i++) ex[i] = (double)w->probe_exposures_us[i];
  cJSON_AddItemToObject(probe, "exposure_schedule_us", numbers(ex, w->n_probe_exposures));
  cJSON_AddNumberToObject(probe, "exposure_latency_frames", w->probe_latency);
  cJSON_AddItemToObject(probe, "sensor", sensor_json(&w->probe_sensor));
  cJSON *scene = cJSON_AddObjectToObject(root, "scene");
  cJSON_AddNumberToObject(scene, "exposure_us", (double)w->scene_exposure_us);
  cJSON_AddItemToObject(scene, "sensor", sensor_json(&w->scene_sensor));
  return root;
}

static int response_csv(const sensor *s, char **out) {
  text_buf b = {0};
  text_printf(&b, "# inverse response: X (radiance x seconds) at which the noiseless output is exactly"
                  " value; value = 255 * min(1, X / x_sat)^(1 / gamma)\n#value,r,g,b\n");
  for (int v = 0; v < 256; v++)
    text_printf(&b, "%d,%.9g,%.9g,%.9g\n", v, sensor_inverse(s, 0, v), sensor_inverse(s, 1, v),
                sensor_inverse(s, 2, v));
  *out = b.data;
  return b.data ? AR_OK : AR_ENOMEM;
}

static int write_text(struct ar_session_writer *wr, const char *rel, char *text) {
  if (!text) return AR_ENOMEM;
  int rc = ar_session_writer_file(wr, rel, text, strlen(text));
  free(text);
  return rc;
}

static int write_camera(struct ar_session_writer *wr, const char *rel, const ar_camera *cam) {
  char path[AR_PATH_MAX], dir[AR_PATH_MAX];
  snprintf(path, sizeof path, "%s/%s", ar_session_writer_dir(wr), rel);
  snprintf(dir, sizeof dir, "%s", path);
  *strrchr(dir, '/') = 0;
  int rc = ar_mkdirs(dir);
  return rc ? rc : ar_cv_write_camera(path, cam, -1);
}

/* The probe's calibration file as `arlux calib probe` writes it (calib/probe_pose.yaml), from the
 * truth: its pose on the board, and a radiometric scale of 1 (both cameras see the same radiance). */
static int write_probe_pose(struct ar_session_writer *wr, const world *w) {
  char path[AR_PATH_MAX + 32];
  snprintf(path, sizeof path, "%s/calib/probe_pose.yaml", ar_session_writer_dir(wr));
  double R[9], t[3], zero = 0, scale[3] = {1, 1, 1}, spread[3] = {0, 0, 0};
  memcpy(R, w->T_board_probe.R, sizeof R);
  memcpy(t, w->T_board_probe.t, sizeof t);
  ar_cv_named_matrix m[] = {
      {"R_board_probe", 3, 3, R, false, false},        {"t_board_probe", 3, 1, t, false, false},
      {"frames", 1, 1, &zero, false, false},            {"avg_reprojection_error", 1, 1, &zero, false, false},
      {"spread_deg", 1, 1, &zero, false, false},        {"spread_m", 1, 1, &zero, false, false},
      {"radiometric_scale", 1, 3, scale, false, false}, {"radiometric_scale_spread", 1, 3, spread, false, false},
      {"radiometric_samples", 1, 1, &zero, false, false},
  };
  return ar_cv_write_matrices(path, m, 9, "arlux synth (the synthetic truth)");
}

/* Each state's lat-long environment (the light the probe sees: the room with its lamp and window, or
 * the sky), half-float EXR: truth/environment_K.exr, K the state (0 before the switch, 1 after). */
static int write_environments(struct ar_session_writer *wr, const world *w) {
  for (int k = 0; k < w->env.n_states; k++) {
    char path[AR_PATH_MAX + 64];
    snprintf(path, sizeof path, "%s/truth/environment_%d.exr", ar_session_writer_dir(wr), k);
    int rc = ar_exr_write(path, &w->env.states[k].map, true);
    if (rc) return rc;
  }
  return AR_OK;
}

int truth_write_static(struct ar_session_writer *wr, const world *w, const char *preset,
                       uint64_t seed, bool noiseless) {
  char *board_yaml, *resp;
  int rc = ar_board_to_yaml(&w->board, &board_yaml);
  if (!rc) rc = write_text(wr, "board.yaml", board_yaml);
  if (!rc) rc = write_camera(wr, "calib/scene.yaml", &w->scene_cam);
  if (!rc) rc = write_camera(wr, "calib/probe.yaml", &w->probe_cam);
  if (!rc) rc = write_probe_pose(wr, w);
  if (!rc) rc = write_camera(wr, "truth/scene_camera.yaml", &w->scene_cam);
  if (!rc) rc = write_camera(wr, "truth/probe_camera.yaml", &w->probe_cam);
  if (!rc) rc = response_csv(&w->scene_sensor, &resp);
  if (!rc) rc = write_text(wr, "truth/response_scene.csv", resp);
  if (!rc) rc = response_csv(&w->probe_sensor, &resp);
  if (!rc) rc = write_text(wr, "truth/response_probe.csv", resp);
  if (rc) return rc;
  cJSON *root = world_json(w, preset, seed, noiseless);
  char *text = cJSON_Print(root);
  cJSON_Delete(root);
  rc = write_text(wr, "truth/world.json", text);
  return rc ? rc : write_environments(wr, w);
}
