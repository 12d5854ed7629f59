/* Radiance images of the scene camera and the probe, by rays through a grid of pixel corners.
 * Pixel (i, j) covers [i - 0.5, i + 0.5] x [j - 0.5, j + 0.5] (OpenCV's centre convention); a ray
 * inside a pixel is the bilinear blend of its corners' rays, exact to far below 1e-4 px for any
 * smooth distortion. */
#include "synth_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct ray_grid {
  int width, height; /* pixels; the grid has (width + 1) x (height + 1) corners */
  double *rays;      /* 3 per corner, camera frame; zero where the model has no ray */
  unsigned char *valid;
};

int ray_grid_create(ray_grid **out, const ar_camera *cam) {
  ray_grid *g = calloc(1, sizeof *g);
  if (!g) return AR_ENOMEM;
  g->width = cam->width, g->height = cam->height;
  size_t n = (size_t)(g->width + 1) * (size_t)(g->height + 1);
  g->rays = calloc(n * 3, sizeof *g->rays);
  g->valid = calloc(n, 1);
  if (!g->rays || !g->valid) {
    ray_grid_destroy(g);
    return AR_ENOMEM;
  }
  for (int y = 0; y <= g->height; y++)
    for (int x = 0; x <= g->width; x++) {
      size_t k = (size_t)y * (size_t)(g->width + 1) + (size_t)x;
      double px[2] = {x - 0.5, y - 0.5};
      g->valid[k] = ar_camera_unproject(cam, px, &g->rays[3 * k]) == AR_OK;
    }
  *out = g;
  return AR_OK;
}

void ray_grid_destroy(ray_grid *g) {
  if (!g) return;
  free(g->rays);
  free(g->valid);
  free(g);
}

/* The ray at (a, b) in [0, 1]^2 inside pixel (x, y); false where a corner has no ray. */
static bool pixel_ray(const ray_grid *g, int x, int y, double a, double b, double ray[3]) {
  size_t stride = (size_t)g->width + 1, k = (size_t)y * stride + (size_t)x;
  if (!g->valid[k] || !g->valid[k + 1] || !g->valid[k + stride] || !g->valid[k + stride + 1])
    return false;
  const double *r00 = &g->rays[3 * k], *r10 = &g->rays[3 * (k + 1)];
  const double *r01 = &g->rays[3 * (k + stride)], *r11 = &g->rays[3 * (k + stride + 1)];
  for (int c = 0; c < 3; c++)
    ray[c] = (1 - a) * (1 - b) * r00[c] + a * (1 - b) * r10[c] + (1 - a) * b * r01[c] + a * b * r11[c];
  return true;
}

/* >>scene ------------------------------------------------------------------------------------- */

enum surface { SURF_TABLE, SURF_PAPER, SURF_INK, SURF_SKY, SURF_BOX };

/* A tag's print at board point (x, y): ink, paper, or -1 when outside its pattern. */
static int pattern_surface(const ar_board_tag *t, const ar_tag_pattern *p, double x, double y) {
  double cell = t->size / p->width_at_border, half = cell * p->total_width / 2;
  double dx = x - t->center[0], dy = y - t->center[1];
  double lx = dx, ly = dy; /* tag frame */
  if (t->rotation != 0) {
    double c = cos(t->rotation), s = sin(t->rotation);
    lx = c * dx + s * dy, ly = -s * dx + c * dy;
  }
  if (fabs(lx) >= half || fabs(ly) >= half) return -1;
  int col = (int)floor((lx + half) / cell), row = (int)floor((half - ly) / cell);
  if (col < 0 || row < 0 || col >= p->total_width || row >= p->total_width) return -1;
  return p->black[row][col] ? SURF_INK : SURF_PAPER;
}

static int tag_surface(const world *w, int i, double x, double y) {
  return pattern_surface(&w->board.tags[i], &w->patterns[i], x, y);
}

/* What the board-frame point (x, y, 0) is printed with. On a grid the black square of tag
 * (c, r) lies inside grid cell (c, r), so one tag is tested; other boards test every tag. */
static enum surface board_surface(const world *w, double x, double y) {
  if (w->has_base_tag) { /* the probe's base plate: the tag with a white margin of a fifth of its size */
    const ar_board_tag *t = &w->base_tag;
    double c = cos(t->rotation), sn = sin(t->rotation), dx = x - t->center[0], dy = y - t->center[1];
    if (fmax(fabs(c * dx + sn * dy), fabs(-sn * dx + c * dy)) < 0.7 * t->size) {
      int sf = pattern_surface(t, &w->base_pattern, x, y);
      return sf < 0 ? SURF_PAPER : (enum surface)sf;
    }
  }
  if (x < w->paper[0] || x > w->paper[2] || y < w->paper[1] || y > w->paper[3]) return SURF_TABLE;
  const ar_board *b = &w->board;
  if (b->grid_cols > 0) {
    double pitch = b->grid_tag_size * (1 + b->grid_spacing);
    int c = (int)floor(x / pitch), r = (int)floor(y / pitch);
    if (c < 0 || r < 0 || c >= b->grid_cols || r >= b->grid_rows) return SURF_PAPER;
    int s = tag_surface(w, r * b->grid_cols + c, x, y);
    return s < 0 ? SURF_PAPER : (enum surface)s;
  }
  for (int i = 0; i < b->n_tags; i++) {
    int s = tag_surface(w, i, x, y);
    if (s >= 0) return (enum surface)s;
  }
  return SURF_PAPER;
}

typedef struct scene_ctx {
  const world *w;
  const env_state *st;
  double R_t[9]; /* R^T of T_cam_board: camera-frame directions to the board frame */
  double eye[3]; /* camera centre in the board frame */
} scene_ctx;

/* The ray in the board frame. */
static void to_board(const scene_ctx *s, const double ray_cam[3], double d[3]) {
  for (int i = 0; i < 3; i++)
    d[i] = s->R_t[3 * i] * ray_cam[0] + s->R_t[3 * i + 1] * ray_cam[1] + s->R_t[3 * i + 2] * ray_cam[2];
}

/* Radiance along a board-frame ray from o: the box, the table or its print (their diffuse part;
 * the table's specular lobe is added by the caller), or the environment where it hits neither. */
static enum surface shade(const world *w, const env_state *st, const double o[3], const double d[3],
                          double rgb[3]) {
  double t_table = d[2] < -1e-12 && o[2] > 0 ? -o[2] / d[2] : INFINITY, t_box;
  int face;
  if (w->box.present && box_hit(&w->box, o, d, &t_box, &face) && t_box < t_table) {
    for (int c = 0; c < 3; c++) rgb[c] = w->box.albedo[c] / M_PI * st->box_face_irradiance[face][c];
    return SURF_BOX;
  }
  if (!isfinite(t_table)) {
    env_lookup(st, d, rgb);
    return SURF_SKY;
  }
  double p[3] = {o[0] + t_table * d[0], o[1] + t_table * d[1], 0}, E[3];
  enum surface hit = board_surface(w, p[0], p[1]);
  if (w->box.present) box_table_irradiance(st, &w->box, p, E);
  else memcpy(E, st->table_irradiance, sizeof E);
  for (int c = 0; c < 3; c++) {
    double albedo = hit == SURF_TABLE ? w->table.rho_d[c] : (hit == SURF_INK ? w->ink_albedo : w->paper_albedo);
    rgb[c] = albedo / M_PI * E[c];
  }
  return hit;
}

static enum surface trace(const scene_ctx *s, const double ray_cam[3], double rgb[3]) {
  double d[3];
  to_board(s, ray_cam, d);
  return shade(s->w, s->st, s->eye, d, rgb);
}

/* The table's Phong specular radiance at the point seen from o along board-frame direction d. */
static void table_specular(const world *w, const env_state *st, const double o[3], const double d[3],
                           double spec[3]) {
  double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  double r[3] = {d[0] / len, d[1] / len, d[2] < 0 ? -d[2] / len : 0};
  if (!w->box.present || !(d[2] < 0)) {
    env_table_specular(st, r, spec);
    return;
  }
  double k = -o[2] / d[2], p[3] = {o[0] + k * d[0], o[1] + k * d[1], 0};
  box_table_specular(st, &w->box, &w->table, p, r, spec);
}

/* Mean radiance of n x n rays in a pixel, stratified or, with on_border, on a grid that includes
 * the pixel's corners and sides; *mixed when they hit different surfaces. A straight edge that
 * crosses a pixel always separates two of its corners, so the border grid never misses one. */
static bool pixel_mean(const scene_ctx *s, const ray_grid *g, int x, int y, int n, bool on_border,
                       double rgb[3], bool *mixed) {
  double sum[3] = {0};
  int first = -1, table_hits = 0;
  *mixed = false;
  for (int j = 0; j < n; j++)
    for (int i = 0; i < n; i++) {
      double ray[3], c[3];
      double a = on_border ? (double)i / (n - 1) : (i + 0.5) / n;
      double b = on_border ? (double)j / (n - 1) : (j + 0.5) / n;
      if (!pixel_ray(g, x, y, a, b, ray)) return false;
      enum surface hit = trace(s, ray, c);
      table_hits += hit == SURF_TABLE;
      if (first < 0) first = (int)hit;
      else if ((int)hit != first) *mixed = true;
      for (int k = 0; k < 3; k++) sum[k] += c[k];
    }
  double spec[3] = {0}, ray[3], d[3];
  if (table_hits && pixel_ray(g, x, y, 0.5, 0.5, ray)) {
    to_board(s, ray, d);
    table_specular(s->w, s->st, s->eye, d, spec);
  }
  double fraction = (double)table_hits / (n * n);
  for (int k = 0; k < 3; k++) rgb[k] = sum[k] / (n * n) + fraction * spec[k];
  return true;
}

void render_scene(const world *w, const env_state *st, const ray_grid *g, const ar_pose *T,
                  ar_image *out) {
  scene_ctx s = {.w = w, .st = st};
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) s.R_t[3 * i + j] = T->R[3 * j + i];
  for (int i = 0; i < 3; i++)
    s.eye[i] = -(s.R_t[3 * i] * T->t[0] + s.R_t[3 * i + 1] * T->t[1] + s.R_t[3 * i + 2] * T->t[2]);
#pragma omp parallel for schedule(dynamic, 4)
  for (int y = 0; y < out->height; y++)
    for (int x = 0; x < out->width; x++) {
      double rgb[3] = {0};
      bool mixed;
      /* 3 x 3 rays on the pixel's corners, sides and centre everywhere; 16 x 16 stratified rays
       * where an edge crosses the pixel. */
      if (pixel_mean(&s, g, x, y, 3, true, rgb, &mixed) && mixed)
        pixel_mean(&s, g, x, y, 16, false, rgb, &mixed);
      float *px = ar_image_at(out, x, y);
      for (int c = 0; c < 3; c++) px[c] = (float)rgb[c];
    }
}

/* >>probe ------------------------------------------------------------------------------------- */

void render_probe(const world *w, const env_state *st, const ray_grid *g, ar_image *out) {
#pragma omp parallel for schedule(dynamic, 8)
  for (int y = 0; y < out->height; y++)
    for (int x = 0; x < out->width; x++) {
      double sum[3] = {0};
      for (int j = 0; j < 2; j++)
        for (int i = 0; i < 2; i++) {
          double ray[3], d[3], rgb[3];
          if (!pixel_ray(g, x, y, (i + 0.5) / 2, (j + 0.5) / 2, ray)) continue; /* outside the circle */
          ar_pose_rotate(&w->T_board_probe, ray, d);
          if (shade(w, st, w->T_board_probe.t, d, rgb) == SURF_TABLE) { /* below its horizon */
            double spec[3];
            table_specular(w, st, w->T_board_probe.t, d, spec);
            for (int c = 0; c < 3; c++) rgb[c] += spec[c];
          }
          for (int c = 0; c < 3; c++) sum[c] += rgb[c] / 4;
        }
      float *px = ar_image_at(out, x, y);
      for (int c = 0; c < 3; c++) px[c] = (float)sum[c];
    }
}
