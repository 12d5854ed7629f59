/* The trace: one JSON object per scene frame (docs/trace-format.md). */
#include "arpipeline.h"

#include <cJSON.h>
#include <stdio.h>

static void add_pose(cJSON *o, const ar_pose *T) {
  double m[16] = {0};
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) m[4 * i + j] = T->R[3 * i + j];
    m[4 * i + 3] = T->t[i];
  }
  m[15] = 1;
  cJSON_AddItemToObject(o, "T_cam_board", cJSON_CreateDoubleArray(m, 16));
}

static void add_lighting(cJSON *o, const ar_pipeline_frame *f) {
  cJSON *e = cJSON_AddObjectToObject(o, "exposure");
  cJSON_AddStringToObject(e, "source", f->exposure_source ? f->exposure_source : "none");
  cJSON_AddItemToObject(e, "rgb_s", cJSON_CreateDoubleArray(f->exposure_rgb_s, 3));
  if (f->paper.samples) {
    cJSON_AddNumberToObject(e, "paper_points", f->paper.samples);
    cJSON_AddItemToObject(e, "paper_value", cJSON_CreateIntArray(f->paper.value, 3));
    cJSON_AddItemToObject(e, "paper_rgb_s", cJSON_CreateDoubleArray(f->paper.seconds, 3));
    cJSON_AddBoolToObject(e, "paper_clipped", f->paper.clipped);
  }
  cJSON *l = cJSON_AddObjectToObject(o, "lighting");
  cJSON_AddNumberToObject(l, "bracket_id", (double)f->bracket_id);
  cJSON_AddNumberToObject(l, "bracket_t_ns", (double)f->bracket_t_ns);
  cJSON_AddBoolToObject(l, "reused", f->lighting_reused);
  cJSON *sh = cJSON_AddArrayToObject(l, "sh");
  for (int i = 0; i < ar_sh_count(f->lighting.sh.order); i++)
    cJSON_AddItemToArray(sh, cJSON_CreateDoubleArray(f->lighting.sh.c[i], 3));
  cJSON *lights = cJSON_AddArrayToObject(l, "lights");
  for (int i = 0; i < f->lighting.n_lights; i++) {
    cJSON *x = cJSON_CreateObject();
    const ar_light *pl = i < f->probe.n_lights ? &f->probe.lights[i] : NULL;
    cJSON_AddNumberToObject(x, "id", pl ? pl->id : i);
    cJSON_AddItemToObject(x, "direction", cJSON_CreateDoubleArray(f->lighting.lights[i].dir, 3));
    cJSON_AddItemToObject(x, "irradiance_rgb", cJSON_CreateDoubleArray(f->lighting.lights[i].irradiance, 3));
    cJSON_AddNumberToObject(x, "solid_angle_sr", f->lighting.lights[i].solid_angle);
    if (pl && pl->placed) cJSON_AddItemToObject(x, "position_m", cJSON_CreateDoubleArray(pl->position, 3));
    else cJSON_AddNullToObject(x, "position_m");
    cJSON_AddNumberToObject(x, "share", f->plan.light_share[i]);
    cJSON_AddBoolToObject(x, "shadow", f->plan.light_shadow[i]);
    cJSON_AddItemToArray(lights, x);
  }
}

static void add_plan(cJSON *o, const ar_pipeline_frame *f) {
  static const char *filters[] = {"none", "hard", "pcf", "pcss"};
  const ar_plan *p = &f->plan;
  cJSON *x = cJSON_AddObjectToObject(o, "plan");
  cJSON_AddBoolToObject(x, "draw", p->draw);
  int region[4] = {p->region[0], p->region[1], p->region[2], p->region[3]};
  cJSON_AddItemToObject(x, "region", cJSON_CreateIntArray(region, 4));
  cJSON_AddStringToObject(x, "shadows", filters[p->options.shadows]);
  cJSON_AddNumberToObject(x, "penumbra_px", p->penumbra_px);
  cJSON_AddStringToObject(x, "object_shadows", p->options.object_shadows_per_vertex ? "per vertex" : "per pixel");
  cJSON_AddBoolToObject(x, "specular", p->options.specular);
  cJSON_AddStringToObject(x, "table_specular", p->options.plane_specular_per_vertex ? "from points" : "per pixel");
  cJSON_AddNumberToObject(x, "sh_order", p->options.sh_order);
  cJSON_AddBoolToObject(x, "ambient_occlusion", p->options.ambient_occlusion);
  cJSON_AddNumberToObject(x, "bracket_count", p->bracket_count);
  cJSON_AddBoolToObject(x, "shadow_maps_drawn", f->shadow_maps_drawn);
  cJSON_AddBoolToObject(x, "shadow_maps_held", f->shadows_held);
  cJSON_AddStringToObject(x, "table_shadows", f->shadows_baked ? "baked" : f->shadows_from_bake ? "from the bake" : "per pixel");
  cJSON *r = cJSON_AddArrayToObject(x, "reasons");
  for (int i = 0; i < p->n_reasons; i++) cJSON_AddItemToArray(r, cJSON_CreateString(p->reasons[i]));
}

char *ar_trace_line(const ar_pipeline_frame *f) {
  cJSON *o = cJSON_CreateObject();
  if (!o) return NULL;
  cJSON_AddNumberToObject(o, "index", f->index);
  cJSON_AddNumberToObject(o, "t_ns", (double)f->t_ns);
  cJSON_AddNumberToObject(o, "sequence", (double)f->sequence);
  cJSON *t = cJSON_AddObjectToObject(o, "tracking");
  cJSON_AddStringToObject(t, "state", ar_track_state_name(f->track_state));
  cJSON_AddBoolToObject(t, "pose_used", f->pose_valid);
  cJSON_AddBoolToObject(t, "pose_reused", f->pose_reused);
  cJSON_AddNumberToObject(t, "tags", f->tags);
  cJSON_AddNumberToObject(t, "rms_px", f->rms_px);
  if (f->pose_valid) add_pose(o, &f->T_cam_board);
  else cJSON_AddNullToObject(o, "T_cam_board");
  if (f->has_lighting) add_lighting(o, f);
  else cJSON_AddNullToObject(o, "lighting");
  if (f->plan.n_reasons) add_plan(o, f);
  else cJSON_AddNullToObject(o, "plan");
  cJSON *c = cJSON_AddObjectToObject(o, "composite");
  cJSON_AddNumberToObject(c, "pixels", (double)f->composite_stats.pixels);
  cJSON_AddNumberToObject(c, "changed", (double)f->composite_stats.changed);
  cJSON_AddNumberToObject(c, "clamped", (double)f->composite_stats.clamped);
  cJSON_AddNumberToObject(c, "not_finite", (double)f->composite_stats.not_finite);
  cJSON *ms = cJSON_AddObjectToObject(o, "ms");
  for (int s = 0; s < AR_STAGE_COUNT; s++) cJSON_AddNumberToObject(ms, ar_stage_names[s], f->ms[s]);
  if (f->note[0]) cJSON_AddStringToObject(o, "note", f->note);
  else cJSON_AddNullToObject(o, "note");
  ar_json_round_numbers(o); /* 10 significant digits, as every command's JSON */
  char *line = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  return line;
}
