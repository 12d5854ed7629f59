/* The live window's drawings (run_overlays.h). */
#include "run_overlays.h"

#include "cli.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const run_view_names[RUN_VIEW_COUNT] = {"composite", "camera", "difference x4"};

static const uint8_t WHITE[3] = {255, 255, 255}, RED[3] = {255, 70, 60}, YELLOW[3] = {255, 230, 40},
                     CYAN[3] = {80, 230, 255};

#define TEXT_PX 11
#define LINE_PX 15
#define CHAR_PX 7 /* about the width of a character of OpenCV's simplex font at TEXT_PX */

/* A line of text, cut (with "...") where it would run past the picture's right edge, or past right_px
 * when that is > 0. */
static void text_within(ar_image *img, int x, int y, const uint8_t c[3], const char *s, int right_px) {
  int right = right_px > 0 ? right_px : img->width - 4, fits = (right - x) / CHAR_PX;
  char cut[256];
  if (fits < 4) return;
  if ((int)strlen(s) > fits && fits < (int)sizeof cut) snprintf(cut, sizeof cut, "%.*s...", fits - 3, s), s = cut;
  double at[2] = {x, y};
  ar_cv_draw_text(img, at, s, TEXT_PX, c);
}

static void text(ar_image *img, int x, int y, const uint8_t c[3], const char *s) { text_within(img, x, y, c, s, 0); }

/* >>views ---------------------------------------------------------------------------------------- */

int run_compose_view(const ar_live_view *v, enum run_view view, ar_image *out) {
  const ar_image *c = &v->composite, *o = &v->original;
  if (!out->data) {
    int rc = ar_image_alloc(out, AR_PIX_RGB8, c->width, c->height);
    if (rc) return rc;
  }
  if (out->width != c->width || out->height != c->height) return AR_EINVAL;
  for (int y = 0; y < c->height; y++) {
    const uint8_t *a = ar_image_at(c, 0, y), *b = ar_image_at(o, 0, y);
    uint8_t *d = ar_image_at(out, 0, y);
    for (int i = 0; i < 3 * c->width; i++) {
      int diff = 4 * abs((int)a[i] - (int)b[i]);
      d[i] = view == RUN_VIEW_COMPOSITE ? a[i] : view == RUN_VIEW_ORIGINAL ? b[i] : (uint8_t)(diff > 255 ? 255 : diff);
    }
  }
  return AR_OK;
}

/* >>insets --------------------------------------------------------------------------------------- */

/* src scaled (nearest) into out's square at (x0, y0) of side s, with a white frame. */
static void paste(ar_image *out, const ar_image *src, int x0, int y0, int s) {
  for (int y = 0; y < s; y++)
    for (int x = 0; x < s; x++) {
      int X = x0 + x, Y = y0 + y;
      if (X < 0 || Y < 0 || X >= out->width || Y >= out->height) continue;
      const uint8_t *p = ar_image_at(src, x * src->width / s, y * src->height / s);
      memcpy(ar_image_at(out, X, Y), p, 3);
    }
  double a[2] = {x0 - 1, y0 - 1}, b[2] = {x0 + s, y0 - 1}, c[2] = {x0 + s, y0 + s}, d[2] = {x0 - 1, y0 + s};
  ar_cv_draw_line(out, a, b, WHITE, 1), ar_cv_draw_line(out, b, c, WHITE, 1);
  ar_cv_draw_line(out, c, d, WHITE, 1), ar_cv_draw_line(out, d, a, WHITE, 1);
}

/* The fused probe, tonemapped, top right; each light circled where the probe sees it, with its id
 * and share of the table's irradiance. */
static void draw_probe(ar_image *out, const ar_live_view *v, const run_facts *f, ar_image *rgb, int64_t *rgb_bracket) {
  const ar_pipeline_frame *fr = &v->frame;
  int s = out->height / 3, x0 = out->width - s - 8, y0 = 8;
  if (!fr->probe_radiance || !f->probe_camera) {
    text(out, x0, y0 + 14, YELLOW, "probe: a static map lights the scene");
    return;
  }
  if (*rgb_bracket != v->probe_bracket_id || !rgb->data) {
    ar_image_free(rgb);
    if (ar_image_tonemap(fr->probe_radiance, 1, rgb)) return;
    *rgb_bracket = v->probe_bracket_id;
  }
  paste(out, rgb, x0, y0, s);
  ar_pose T_probe_board;
  ar_pose_inverse(&T_probe_board, f->T_board_probe);
  for (int i = 0; i < fr->probe.n_lights; i++) {
    const ar_light *L = &fr->probe.lights[i];
    double d[3], px[2];
    ar_pose_rotate(&T_probe_board, L->dir, d);
    if (ar_camera_project(f->probe_camera, d, px)) continue;
    double c[2] = {x0 + px[0] * s / f->probe_camera->width, y0 + px[1] * s / f->probe_camera->height};
    ar_cv_draw_circle(out, c, 9, RED, 2);
    char label[48];
    snprintf(label, sizeof label, "%d: %.0f%%", L->id, 100 * L->share);
    text(out, (int)c[0] + 11, (int)c[1] + 4, RED, label);
  }
  char caption[96];
  snprintf(caption, sizeof caption, "probe, bracket %lld%s", (long long)fr->bracket_id,
           f->status->lighting_frozen ? " (frozen)" : "");
  text(out, x0, y0 + s + 15, WHITE, caption);
}

/* Irradiance at a board-frame normal: the ambient SH and every light over its cosine. */
static void irradiance(const ar_render_lighting *l, const double n[3], double E[3]) {
  ar_sh_irradiance_any(&l->sh, n, E);
  for (int i = 0; i < l->n_lights; i++) {
    double c = n[0] * l->lights[i].dir[0] + n[1] * l->lights[i].dir[1] + n[2] * l->lights[i].dir[2];
    for (int k = 0; c > 0 && k < 3; k++) E[k] += l->lights[i].irradiance[k] * c;
  }
}

/* A white diffuse sphere lit by the current lighting, as the scene camera would see it (from above
 * when there is no pose), bottom right; exposed so that its brightest point is near white. */
static void draw_sphere(ar_image *out, const ar_live_view *v) {
  const ar_pipeline_frame *fr = &v->frame;
  int s = out->height / 4, x0 = out->width - s - 8, y0 = out->height - s - 8 - 3 * LINE_PX;
  if (!fr->has_lighting) return;
  static double E[160][160][3]; /* the display thread's alone */
  if (s > 160) s = 160;
  double peak = 1e-12;
  for (int y = 0; y < s; y++)
    for (int x = 0; x < s; x++) {
      double u = (2.0 * x + 1) / s - 1, w = (2.0 * y + 1) / s - 1, r2 = u * u + w * w;
      E[y][x][0] = -1;
      if (r2 >= 1) continue;
      double n_cam[3] = {u, w, -sqrt(1 - r2)}, n[3];
      if (fr->pose_valid) {
        ar_pose T_board_cam;
        ar_pose_inverse(&T_board_cam, &fr->T_cam_board);
        ar_pose_rotate(&T_board_cam, n_cam, n);
      } else {
        n[0] = u, n[1] = -w, n[2] = -n_cam[2];
      }
      irradiance(&fr->lighting, n, E[y][x]);
      for (int k = 0; k < 3; k++) peak = fmax(peak, E[y][x][k]);
    }
  for (int y = 0; y < s; y++)
    for (int x = 0; x < s; x++) {
      if (E[y][x][0] < 0) continue;
      uint8_t *p = ar_image_at(out, x0 + x, y0 + y);
      for (int k = 0; k < 3; k++) p[k] = (uint8_t)lrint(255 * pow(fmax(E[y][x][k], 0) / peak, 1 / 2.2));
    }
  text(out, x0, y0 - 5, WHITE, "lit sphere");
}

/* >>text ----------------------------------------------------------------------------------------- */

/* The planner's lines, left of the probe's inset (right_px). */
static void draw_planner(ar_image *out, const ar_live_view *v, int *y, int right_px) {
  const ar_plan *p = &v->frame.plan;
  for (int i = 0; i < p->n_reasons; i++, *y += LINE_PX) text_within(out, 8, *y, CYAN, p->reasons[i], right_px);
  if (p->n_reasons == 0) text(out, 8, *y, CYAN, "planner: nothing drawn this frame"), *y += LINE_PX;
}

static const char *shadow_name(ar_shadow_filter s) {
  static const char *const names[] = {"none", "hard", "PCF", "PCSS"};
  return s >= 0 && s <= 3 ? names[s] : "?";
}

static void draw_stats(ar_image *out, const ar_live_view *v, const run_facts *f) {
  const ar_pipeline_frame *fr = &v->frame;
  char line[256];
  int y = out->height - 8 - 2 * LINE_PX;
  snprintf(line, sizeof line, "%.1f fps, latency %.0f ms (p95 %.0f), frame %d, %ld dropped, %d queued", f->display_fps,
           f->latency_p50_ms, f->latency_p95_ms, fr->index, f->status->scene_dropped, v->scene_queued);
  text(out, 8, y, WHITE, line);
  int n = 0;
  for (int s = 0; s < AR_STAGE_COUNT; s++)
    if (fr->ms[s] > 0) n += snprintf(line + n, sizeof line - (size_t)n, "%s %.1f  ", ar_stage_names[s], fr->ms[s]);
  if (n == 0) snprintf(line, sizeof line, "no stage ran");
  text(out, 8, y + LINE_PX, WHITE, line);
  snprintf(line, sizeof line, "shadows %s, AO %s, specular %s, planner %s, %s tags, RMS %.2f px", shadow_name(f->effects->shadows),
           f->effects->ambient_occlusion ? "on" : "off", f->effects->specular ? "on" : "off", f->planner ? "on" : "off",
           fr->pose_valid ? "posed by" : "no pose from", fr->rms_px);
  text(out, 8, y - LINE_PX, WHITE, line);
}

/* Problems, always shown: a camera lost, no pose, no lighting, the recording's state. */
static void draw_problems(ar_image *out, const ar_live_view *v, const run_facts *f, int *y) {
  const ar_live_status *s = f->status;
  const ar_pipeline_frame *fr = &v->frame;
  if (s->scene_lost) text(out, 8, *y, RED, s->scene_problem), *y += LINE_PX;
  if (s->probe_lost) text(out, 8, *y, RED, s->probe_problem), *y += LINE_PX;
  if (!fr->pose_valid) text(out, 8, *y, RED, "tracking lost: no board pose (is the board in view?)"), *y += LINE_PX;
  if (!fr->has_lighting) text(out, 8, *y, RED, "no lighting yet: no probe bracket fused"), *y += LINE_PX;
  char line[AR_PATH_MAX + 64];
  if (s->recording) {
    snprintf(line, sizeof line, "REC %s: %d + %d frames", s->record_dir, s->recorded[0], s->recorded[1]);
    text(out, 8, *y, RED, line), *y += LINE_PX;
  }
  if (f->message && f->message[0]) text(out, 8, *y, YELLOW, f->message), *y += LINE_PX;
}

static void draw_help(ar_image *out) {
  static const char *const keys[] = {"h  this list",          "v  cycle the view (composite, camera, difference)",
                                     "t  tags and the board's axes", "l  the probe and its lights",
                                     "o  a sphere lit by the current lighting", "p  the planner's decisions",
                                     "m  frame rate, latency, stage times", "b  the problems banner", "1  shadows: PCSS, PCF, hard, none",
                                     "2  ambient occlusion on/off", "3  specular on/off", "4  the planner on/off",
                                     "f  freeze the lighting",  "c  screenshot (PNG and EXR)",
                                     "r  start/stop recording", "q, Esc  quit"};
  int n = (int)(sizeof keys / sizeof keys[0]), y = (out->height - n * LINE_PX) / 2;
  for (int i = 0; i < n; i++) text(out, out->width / 4, y + i * LINE_PX, YELLOW, keys[i]);
}

void run_draw_overlays(ar_image *out, const ar_live_view *v, const run_overlays *o, const run_facts *f, ar_image *probe_rgb,
                       int64_t *probe_rgb_bracket) {
  const ar_pipeline_frame *fr = &v->frame;
  if (o->tags) {
    ar_board_pose pose = {.valid = fr->pose_valid, .T_cam_board = fr->T_cam_board, .rms_px = fr->rms_px, .tags = fr->tags};
    ar_draw_tags(out, fr->detections, fr->n_detections, f->board, f->scene_camera, &pose);
  }
  if (o->probe) draw_probe(out, v, f, probe_rgb, probe_rgb_bracket);
  if (o->sphere) draw_sphere(out, v);
  int y = o->tags ? 44 : 20;
  if (o->problems) draw_problems(out, v, f, &y);
  if (o->planner) draw_planner(out, v, &y, o->probe ? out->width - out->height / 3 - 16 : 0);
  if (o->stats) draw_stats(out, v, f);
  if (o->help) draw_help(out);
}
