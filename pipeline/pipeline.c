/* The per-frame pipeline: a probe bracket becomes lighting (fusion, SH and lights); a scene frame is
 * decoded, its board pose tracked, its effects planned, the virtual objects drawn with and without
 * and composited into it. The live run and the replay both drive this object. */
#include "arpipeline.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const ar_stage_names[AR_STAGE_COUNT] = {"decode", "hdr", "lighting", "pose", "plan", "ao", "render", "composite"};

#define PAPER_CHECK_FRAMES 60 /* the paper's check against the index's exposure: the median of 2 s of frames */

struct ar_pipeline {
  ar_pipeline_desc desc;
  ar_scene scene;
  ar_ao_gpu *dynamic_ao;     /* when an object spins: the table's AO redone each frame */
  bool have_t0;
  int64_t t0_ns;             /* the first scene frame's time: the spin's angle 0 */
  ar_camera render_camera;   /* undistorted, with the lens's margin */
  ar_lens_warp *warp;
  ar_renderer *renderer;
  ar_render_output render;
  ar_camera_tone tone;
  double tone_seconds[3];
  bool have_paper, warned_paper;
  double paper_seconds[3];   /* the last exposure the paper gave (footage without exposures) */
  double paper_ratio[PAPER_CHECK_FRAMES]; /* the paper's exposure over the index's, the last frames' */
  int paper_ratios;
  ar_detector *detector;
  ar_detection *detections;
  ar_pose_tracker tracker;
  bool have_good_pose, pose_given;
  ar_pose good_pose, given_pose;  /* given: ar_pipeline_give_pose's, for the next frame */
  int64_t good_pose_t_ns;
  ar_hdr_fuser *fuser;
  ar_lighting *lighting;
  ar_image probe_rgb[AR_BRACKET_MAX];
  ar_glossy *glossy;         /* the ambient prefiltered for narrow Phong lobes (specular objects only) */
  ar_image probe_latlong;    /* the fused probe as a lat-long map, the glossy maps' source */
  /* the current lighting */
  bool has_lighting, lighting_reused, warned_lighting, warned_pose;
  ar_render_lighting light;
  ar_lighting_frame probe_frame;
  ar_hdr_stats probe_stats;
  const ar_image *probe_radiance;
  int64_t bracket_id, bracket_t_ns;
  int bracket_count;
  double ms_hdr, ms_lighting;  /* of the brackets since the last scene frame */
  /* frames */
  ar_image original, gray, composite;
  ar_timing *timing;
};

static int make_scene(ar_pipeline *p) {
  const ar_pipeline_desc *d = &p->desc;
  ar_ao_options ao = {.samples = d->ao_samples ? d->ao_samples : d->scene->ao_samples ? d->scene->ao_samples : 64,
                      .seed = 1};
  int rc = ar_scene_build(d->scene, &ao, 0, &p->scene);
  if (!rc && ar_scene_moves(&p->scene)) rc = ar_ao_gpu_create(&p->dynamic_ao);
  if (rc) ar_log(AR_LOG_ERROR, "%s: its meshes cannot be prepared", d->scene->path);
  return rc;
}

static int make_renderer(ar_pipeline *p) {
  int rc = ar_lens_warp_create(&p->warp, &p->desc.scene_camera, &p->render_camera);
  if (!rc) rc = ar_renderer_create(&p->renderer, &(ar_renderer_desc){.width = p->render_camera.width,
                                                                       .height = p->render_camera.height,
                                                                       .msaa = p->desc.msaa});
  if (rc) ar_log(AR_LOG_ERROR, "the renderer cannot be made for a %dx%d camera on %s", p->desc.scene_camera.width,
                 p->desc.scene_camera.height, ar_gl_describe());
  return rc;
}

static int make_tracking(ar_pipeline *p) {
  p->detections = calloc(AR_BOARD_MAX_TAGS, sizeof *p->detections);
  if (!p->detections) return AR_ENOMEM;
  /* quad decimation 2 halves the detector's time from 640 px up; below that it loses the board's tags */
  double decimate = p->desc.scene_camera.width >= 640 ? 2 : 1;
  ar_detector_desc dd = {.family = p->desc.board->family, .border_bits = p->desc.board->border_bits, .decimate = decimate};
  return ar_detector_create(&p->detector, &dd);
}

/* Glossy maps (of the given lat-long width) when a virtual object is shiny: rho_s at least
 * AR_GLOSSY_MIN_SPECULAR. Below, the ambient specular is too small a share for the SH's blur of its
 * lobe to show: the bundled vase (rho_s 0.12, n 60) changes by at most 4 codes (0.2 on average) with
 * them, and they cost 54 ms a bracket on this machine's llvmpipe build. */
#define AR_GLOSSY_MIN_SPECULAR 0.2
#define PROBE_LATLONG_WIDTH 256 /* the fused probe resampled for the glossy maps: 1.4 degrees a texel */
static int make_glossy(ar_pipeline *p, int width) {
  bool shiny = false;
  for (int i = 0; i < p->desc.scene->n_objects; i++)
    shiny |= p->desc.scene->objects[i].material.specular >= AR_GLOSSY_MIN_SPECULAR;
  if (!shiny || !p->desc.effects.specular || p->desc.no_glossy) return AR_OK;
  return ar_glossy_create(&p->glossy, &(ar_glossy_desc){.source_width = width});
}

static int make_lighting(ar_pipeline *p) {
  const ar_pipeline_desc *d = &p->desc;
  int order = d->sh_order ? d->sh_order : AR_SH_ORDER_DEFAULT;
  if (!d->has_probe) {
    if (!d->static_env) {
      ar_log(AR_LOG_ERROR, "no probe stream and no environment map (--env MAP): nothing to light the scene with");
      return AR_EINVAL;
    }
    int rc = d->static_env->width == 2 * d->static_env->height ? make_glossy(p, d->static_env->width) : AR_OK;
    if (!rc) rc = ar_render_lighting_from_latlong(d->static_env, order, AR_RENDER_MAX_LIGHTS,
                                                  d->light_threshold ? d->light_threshold : AR_LIGHT_THRESHOLD_DEFAULT,
                                                  d->scene->table_material.diffuse, p->glossy, &p->light);
    if (rc) ar_log(AR_LOG_ERROR, "the environment map gives no usable lighting");
    p->has_lighting = !rc;
    p->bracket_id = -1;
    return rc;
  }
  int rc = ar_hdr_fuser_create(&p->fuser, d->probe_camera.width, d->probe_camera.height, &d->probe_response, NULL);
  ar_lighting_desc ld = {.probe = {.camera = &p->desc.probe_camera, .T_board_probe = &p->desc.T_board_probe},
                         .order = order,
                         .lights = {.threshold = d->light_threshold ? d->light_threshold : AR_LIGHT_THRESHOLD_DEFAULT, .max_lights = AR_RENDER_MAX_LIGHTS},
                         .dering = true};
  memcpy(ld.ground_albedo, d->scene->table_material.diffuse, sizeof ld.ground_albedo);
  ar_scene_model *room = &ld.lights.scene; /* the lights' rays start at the probe and meet the room */
  room->kind = d->scene->room_kind == 1 ? AR_SCENE_CEILING : d->scene->room_kind == 2 ? AR_SCENE_ROOM : AR_SCENE_NONE;
  room->ceiling_z = d->scene->room_ceiling_z;
  memcpy(room->room_min, d->scene->room_min, sizeof room->room_min);
  memcpy(room->room_max, d->scene->room_max, sizeof room->room_max);
  memcpy(room->origin, d->T_board_probe.t, sizeof room->origin);
  if (!rc) rc = ar_lighting_create(&p->lighting, &ld);
  if (!rc) rc = make_glossy(p, PROBE_LATLONG_WIDTH);
  if (!rc && p->glossy) rc = ar_image_alloc(&p->probe_latlong, AR_PIX_RGBF, PROBE_LATLONG_WIDTH, PROBE_LATLONG_WIDTH / 2);
  for (int i = 0; i < AR_BRACKET_MAX && !rc; i++)
    rc = ar_image_alloc(&p->probe_rgb[i], AR_PIX_RGB8, d->probe_camera.width, d->probe_camera.height);
  return rc;
}

int ar_pipeline_create(ar_pipeline **out, const ar_pipeline_desc *desc) {
  *out = NULL;
  if (!desc || !desc->scene || !desc->board || ar_camera_validate(&desc->scene_camera)) return AR_EINVAL;
  ar_pipeline *p = calloc(1, sizeof *p);
  if (!p) return AR_ENOMEM;
  p->desc = *desc;
  ar_pose_tracker_init(&p->tracker, &desc->scene_camera, desc->board, desc->pose_filter);
  p->bracket_count = 3;
  int w = desc->scene_camera.width, h = desc->scene_camera.height;
  int rc = ar_timing_create(&p->timing);
  if (!rc) rc = make_scene(p);
  if (!rc) rc = make_renderer(p);
  if (!rc) rc = make_tracking(p);
  if (!rc) rc = make_lighting(p);
  if (!rc) rc = ar_image_alloc(&p->original, AR_PIX_RGB8, w, h);
  if (!rc) rc = ar_image_alloc(&p->gray, AR_PIX_GRAY8, w, h);
  if (!rc) rc = ar_image_alloc(&p->composite, AR_PIX_RGB8, w, h);
  if (rc) {
    ar_pipeline_destroy(p);
    return rc;
  }
  *out = p;
  return AR_OK;
}

void ar_pipeline_destroy(ar_pipeline *p) {
  if (!p) return;
  ar_scene_free(&p->scene);
  ar_ao_gpu_destroy(p->dynamic_ao);
  ar_render_output_free(&p->render);
  ar_renderer_destroy(p->renderer);
  ar_lens_warp_destroy(p->warp);
  ar_detector_destroy(p->detector);
  free(p->detections);
  ar_hdr_fuser_destroy(p->fuser);
  ar_glossy_destroy(p->glossy);
  ar_image_free(&p->probe_latlong);
  ar_lighting_destroy(p->lighting);
  for (int i = 0; i < AR_BRACKET_MAX; i++) ar_image_free(&p->probe_rgb[i]);
  ar_image_free(&p->original);
  ar_image_free(&p->gray);
  ar_image_free(&p->composite);
  ar_timing_destroy(p->timing);
  free(p);
}

void ar_pipeline_set_effects(ar_pipeline *p, const ar_render_options *effects, bool planner) {
  p->desc.effects = *effects, p->desc.planner = planner;
}

const ar_timing *ar_pipeline_timing(const ar_pipeline *p) { return p->timing; }
double ar_pipeline_ao_ms(const ar_pipeline *p) { return p->scene.ao_ms; }

/* >>the probe ------------------------------------------------------------------------------------ */

/* The glossy maps from the fused probe: resampled into a lat-long map in the board frame at the
 * scene camera's radiance (probe_scale), its lights taken out as the lighting's threshold does. */
static int probe_glossy(ar_pipeline *p, const ar_image *radiance) {
  const ar_pipeline_desc *d = &p->desc;
  static const double black[3] = {0, 0, 0};
  int rc = ar_probe_to_latlong(&d->probe_camera, &d->T_board_probe, radiance, black, &p->probe_latlong);
  for (int y = 0; !rc && y < p->probe_latlong.height; y++) {
    float *px = ar_image_at(&p->probe_latlong, 0, y);
    for (int x = 0; x < p->probe_latlong.width; x++, px += 3)
      for (int c = 0; c < 3; c++) px[c] *= (float)d->probe_scale[c];
  }
  if (!rc) rc = ar_render_glossy_update(p->glossy, &p->probe_latlong, AR_RENDER_MAX_LIGHTS,
                                        d->light_threshold ? d->light_threshold : AR_LIGHT_THRESHOLD_DEFAULT, d->scene->table_material.diffuse);
  return rc;
}

int ar_pipeline_probe(ar_pipeline *p, const ar_bracket *b, int64_t t_ns) {
  if (!p->desc.has_probe) return AR_ESTATE;
  ar_hdr_frame hdr;
  int rc = ar_hdr_fuser_fuse(p->fuser, b->images, b->seconds, b->count, b->id, t_ns, &hdr);
  if (rc) {
    ar_log(AR_LOG_WARN, "probe bracket %lld: not fused (%s); the lighting stays as it was", (long long)b->id, ar_strerror(rc));
    return rc;
  }
  p->ms_hdr += hdr.ms;
  int64_t t0 = ar_now_ns();
  ar_lighting_frame f;
  ar_render_lighting l;
  rc = ar_lighting_update(p->lighting, hdr.radiance, t_ns, &f);
  if (!rc) rc = ar_render_lighting_from_frame(&f, p->desc.probe_scale, p->desc.T_board_probe.t, &l);
  if (!rc && p->glossy && probe_glossy(p, hdr.radiance) == AR_OK) l.glossy = p->glossy;
  p->ms_lighting += (double)(ar_now_ns() - t0) * 1e-6;
  if (rc) {
    if (!p->warned_lighting)
      ar_log(AR_LOG_WARN, "probe bracket %lld: its lighting is not finite; the last good lighting stands in (said once)",
             (long long)b->id);
    p->warned_lighting = true;
    p->lighting_reused = p->has_lighting;
    return AR_OK;
  }
  p->light = l, p->probe_frame = f, p->probe_stats = hdr.stats, p->probe_radiance = hdr.radiance;
  p->has_lighting = true, p->lighting_reused = false;
  p->bracket_id = b->id, p->bracket_t_ns = t_ns, p->bracket_count = b->count;
  ar_timing_add(p->timing, "hdr", (int64_t)(hdr.ms * 1e6));
  ar_timing_add(p->timing, "lighting", (int64_t)((double)(ar_now_ns() - t0)));
  return AR_OK;
}

/* >>a scene frame -------------------------------------------------------------------------------- */

static void to_gray(const ar_image *rgb, ar_image *gray) {
  for (int y = 0; y < rgb->height; y++) {
    const uint8_t *s = ar_image_at(rgb, 0, y);
    uint8_t *d = ar_image_at(gray, 0, y);
    for (int x = 0; x < rgb->width; x++, s += 3) d[x] = (uint8_t)((77 * s[0] + 150 * s[1] + 29 * s[2] + 128) >> 8);
  }
}

/* How long the last good pose stands in for a frame without one (the camera moves on: longer, and the
 * object would drift off its place). */
#define POSE_HOLD_NS 100000000

void ar_pipeline_give_pose(ar_pipeline *p, const ar_pose *T) { p->given_pose = *T, p->pose_given = true; }

/* The board's pose: tags, one PnP, the pose filter (or the pose given for this frame); a missing
 * or non-finite pose is held from the last good one for POSE_HOLD_NS. */

static void track(ar_pipeline *p, int64_t t_ns, ar_pipeline_frame *f) {
  int n = 0;
  ar_board_pose bp = {0};
  ar_tracked_pose tp = {0};
  bool given = p->pose_given;
  if (given) { /* from elsewhere: no tags looked for, no filter */
    tp.valid = true, tp.filtered = p->given_pose, tp.state = AR_TRACK_TRACKING;
    p->pose_given = false;
  } else {
    if (ar_detect(p->detector, &p->gray, p->detections, AR_BOARD_MAX_TAGS, &n) == AR_OK)
      ar_board_estimate_pose(p->desc.board, &p->desc.scene_camera, p->detections, n < AR_BOARD_MAX_TAGS ? n : AR_BOARD_MAX_TAGS,
                             0, &bp);
    ar_pose_track(&p->tracker, &bp, t_ns, &tp);
  }
  f->track_state = tp.state, f->tags = bp.tags, f->rms_px = bp.valid ? bp.rms_px : 0;
  f->detections = p->detections, f->n_detections = n < AR_BOARD_MAX_TAGS ? n : AR_BOARD_MAX_TAGS;
  bool finite = tp.valid && ar_pose_is_valid(&tp.filtered, 1e-6);
  if (finite) {
    p->good_pose = tp.filtered, p->have_good_pose = true, p->good_pose_t_ns = t_ns;
  } else if (tp.valid && !p->warned_pose) {
    ar_log(AR_LOG_WARN, "scene frame %d: the %s pose is not finite or not rigid; the last good pose stands in (said once)",
           f->index, given ? "given" : "tracked");
    p->warned_pose = true;
  }
  f->pose_reused = !finite && p->have_good_pose && t_ns - p->good_pose_t_ns <= POSE_HOLD_NS;
  f->pose_valid = finite || f->pose_reused;
  if (f->pose_valid) f->T_cam_board = p->good_pose;
}


static void plan(ar_pipeline *p, ar_pipeline_frame *f) {
  ar_plan_input in = {.scene = &p->scene.view, .lighting = &p->light, .camera = &p->render_camera, .warp = p->warp,
                      .frame_width = p->desc.scene_camera.width, .frame_height = p->desc.scene_camera.height,
                      .T_cam_board = &f->T_cam_board, .all = p->desc.effects, .enabled = p->desc.planner,
                      .probe = p->desc.has_probe ? &p->probe_stats : NULL,
                      .probe_pixels = p->desc.probe_camera.width * p->desc.probe_camera.height,
                      .bracket_count = p->bracket_count, .moving = p->dynamic_ao != NULL};
  ar_plan_frame(&in, &f->plan);
}

/* Draws with the plan's effects inside the region the plan names (in the render camera's image). */
static int render(ar_pipeline *p, ar_pipeline_frame *f) {
  ar_render_lighting l = p->light;
  for (int i = 0; i < l.n_lights; i++) l.lights[i].casts_shadow = f->plan.light_shadow[i];
  ar_render_options o = f->plan.options;
  memcpy(o.region, f->plan.render_region, sizeof o.region);
  return ar_renderer_draw(p->renderer, &p->scene.view, &l, &p->render_camera, &f->T_cam_board, &o, &p->render, NULL);
}

static void stage(ar_pipeline *p, ar_pipeline_frame *f, enum ar_stage s, int64_t *t) {
  int64_t now = ar_now_ns();
  f->ms[s] = (double)(now - *t) * 1e-6;
  ar_timing_add(p->timing, ar_stage_names[s], now - *t);
  *t = now;
}

static void frame_header(ar_pipeline *p, int index, const ar_frame_meta *meta, ar_pipeline_frame *f) {
  memset(f, 0, sizeof *f);
  f->index = index;
  f->t_ns = meta->t_ns, f->sequence = meta->sequence;
  f->original = &p->original, f->composite = &p->composite;
  f->ms[AR_STAGE_HDR] = p->ms_hdr, f->ms[AR_STAGE_LIGHTING] = p->ms_lighting;
  p->ms_hdr = p->ms_lighting = 0;
  f->has_lighting = p->has_lighting, f->lighting_reused = p->lighting_reused;
  f->bracket_id = p->has_lighting ? p->bracket_id : -1, f->bracket_t_ns = p->bracket_t_ns;
  f->lighting = p->light, f->probe = p->probe_frame, f->probe_radiance = p->probe_radiance;
}

static int compare_ratios(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* The paper against the index's exposure: said once when the median of the last PAPER_CHECK_FRAMES
 * measures is more than 10 % off (one frame alone may be: the light changed before the probe's next
 * bracket told: a lamp switched on leaves the light behind for about half a second). */
static void check_paper(ar_pipeline *p, int index, double seconds, double paper_seconds, double albedo) {
  p->paper_ratio[p->paper_ratios++ % PAPER_CHECK_FRAMES] = paper_seconds / seconds;
  if (p->paper_ratios < PAPER_CHECK_FRAMES || p->warned_paper) return;
  double sorted[PAPER_CHECK_FRAMES];
  memcpy(sorted, p->paper_ratio, sizeof sorted);
  qsort(sorted, PAPER_CHECK_FRAMES, sizeof *sorted, compare_ratios);
  double off = sorted[PAPER_CHECK_FRAMES / 2] - 1;
  if (fabs(off) <= 0.10) return;
  /* the paper brighter than the probe's light makes it, and the probe clipped: the likely cause named */
  if (off > 0 && p->desc.has_probe && p->probe_stats.saturated > 0)
    ar_log(AR_LOG_WARN, "scene frames to %d: the paper is %.0f %% brighter than the probe's lighting makes it (the median of "
                        "%d frames), and the probe's last bracket left %ld texels saturated even at its shortest exposure: "
                        "a light brighter than the probe can measure, so the lighting is too weak (record the probe with "
                        "--adaptive for shorter exposures, or put an ND filter on it) (said once)",
           index, 100 * off, PAPER_CHECK_FRAMES, p->probe_stats.saturated);
  else
    ar_log(AR_LOG_WARN, "scene frames to %d: their exposure %.6g s and the paper's (albedo %.2f) differ by %+.0f %% (the median "
                        "of %d frames): the response, the paper's albedo or the light is off (said once)",
           index, seconds, albedo, 100 * off, PAPER_CHECK_FRAMES);
  p->warned_paper = true;
}

/* The frame's exposure per channel: the index's where it has one (the paper's measure then a check,
 * a disagreement over 10 % said once), else the paper's (this frame's, or the last one seen), else 1 s. */
static void exposure(ar_pipeline *p, const ar_frame_meta *meta, ar_pipeline_frame *f) {
  double albedo = p->desc.paper_albedo > 0 ? p->desc.paper_albedo : AR_PAPER_ALBEDO;
  bool measured = f->pose_valid && f->has_lighting &&
                  ar_paper_exposure_measure(&p->original, &p->desc.scene_camera, p->desc.board, &f->T_cam_board, &p->light,
                                            (const double(*)[256])p->desc.scene_response.exposure, albedo, &f->paper) == AR_OK &&
                  f->paper.valid;
  if (measured && meta->exposure_us <= 0) memcpy(p->paper_seconds, f->paper.seconds, sizeof p->paper_seconds), p->have_paper = true;
  if (meta->exposure_us > 0) {
    double s = meta->exposure_us * 1e-6;
    f->exposure_rgb_s[0] = f->exposure_rgb_s[1] = f->exposure_rgb_s[2] = s, f->exposure_source = "index";
    if (measured) check_paper(p, f->index, s, f->paper.seconds[1], albedo);
  } else if (p->have_paper) {
    memcpy(f->exposure_rgb_s, p->paper_seconds, sizeof f->exposure_rgb_s);
    f->exposure_source = measured ? "paper" : "paper held";
  } else {
    f->exposure_rgb_s[0] = f->exposure_rgb_s[1] = f->exposure_rgb_s[2] = 1, f->exposure_source = "none";
  }
  f->exposure_s = f->exposure_rgb_s[1];
}

int ar_pipeline_scene(ar_pipeline *p, int index, const char *pixel_format, const ar_frame_meta *meta,
                      const uint8_t *bytes, size_t size, ar_pipeline_frame *f) {
  frame_header(p, index, meta, f);
  int64_t t = ar_now_ns();
  const ar_camera *cam = &p->desc.scene_camera;
  int rc = ar_frame_decode(pixel_format, cam->width, cam->height, 0, bytes, size, AR_PIX_RGB8, &p->original, &f->degraded);
  if (rc) {
    snprintf(f->note, sizeof f->note, "frame %llu: not decodable as %dx%d %s (%s)", (unsigned long long)meta->sequence,
             cam->width, cam->height, pixel_format, ar_strerror(rc));
    return AR_EDECODE;
  }
  if (f->degraded) snprintf(f->note, sizeof f->note, "frame %llu: the decoder warned (a cut or damaged JPEG); shown as decoded",
                            (unsigned long long)meta->sequence);
  stage(p, f, AR_STAGE_DECODE, &t);
  to_gray(&p->original, &p->gray);
  track(p, meta->t_ns, f);
  stage(p, f, AR_STAGE_POSE, &t);
  exposure(p, meta, f);
  memcpy(p->composite.data, p->original.data, p->original.stride * (size_t)p->original.height);
  if (!f->pose_valid || !f->has_lighting) {
    if (!f->note[0])
      snprintf(f->note, sizeof f->note, "%s", !f->has_lighting ? "no lighting yet (no probe bracket fused): the frame passes through"
                                                                : "no board pose: the frame passes through");
    return AR_OK;
  }
  if (p->desc.scene->n_objects == 0) return AR_OK; /* nothing virtual: decode, pose and lighting only */
  if (p->dynamic_ao) {
    if (!p->have_t0) p->t0_ns = meta->t_ns, p->have_t0 = true;
    rc = ar_scene_turn(&p->scene, p->desc.scene, (double)(meta->t_ns - p->t0_ns) * 1e-9);
    if (rc) return rc;
  }
  plan(p, f);
  stage(p, f, AR_STAGE_PLAN, &t);
  if (!f->plan.draw) return AR_OK;
  if (p->dynamic_ao && f->plan.options.ambient_occlusion) {
    rc = ar_scene_dynamic_ao(&p->scene, p->desc.scene, p->dynamic_ao, NULL, NULL);
    if (rc) {
      snprintf(f->note, sizeof f->note, "the dynamic AO failed (%s): the frame passes through", ar_strerror(rc));
      return AR_OK;
    }
    stage(p, f, AR_STAGE_AO, &t);
  }
  rc = render(p, f);
  stage(p, f, AR_STAGE_RENDER, &t);
  f->shadow_maps_drawn = p->render.shadow_maps_drawn;
  f->shadows_baked = p->render.shadows_baked, f->shadows_from_bake = p->render.shadows_from_bake;
  f->shadows_held = p->render.shadows_held;
  if (rc) {
    snprintf(f->note, sizeof f->note, "the draw failed (%s): the frame passes through", ar_strerror(rc));
    return AR_OK;
  }
  if (memcmp(f->exposure_rgb_s, p->tone_seconds, sizeof p->tone_seconds) != 0) {
    rc = ar_camera_tone_init_rgb(&p->tone, (const double(*)[256])p->desc.scene_response.exposure, f->exposure_rgb_s);
    if (rc) return rc;
    memcpy(p->tone_seconds, f->exposure_rgb_s, sizeof p->tone_seconds);
  }
  rc = ar_composite(p->warp, &p->render, &p->original, &p->tone, f->plan.region, p->desc.differential, &p->composite,
                    &f->composite_stats);
  stage(p, f, AR_STAGE_COMPOSITE, &t);
  return rc;
}
