/* A real box on the table: where rays hit it, the irradiance of its faces, and the light it takes
 * from the table around it (its shadow and its occlusion of the sky). */
#include "synth_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define GRID_STEP 0.004     /* metres between shadow grid points */
#define GRID_ENV_DS 8       /* the environment downsampled by 8 for the grid: 64 x 32 */
#define DISC_MARGIN 0.03    /* metres: a disc's rays spread at most this far around the box */

bool box_hit(const box *b, const double o[3], const double d[3], double *t, int *face) {
  double t_near = -INFINITY, t_far = INFINITY;
  int axis = -1;
  for (int a = 0; a < 3; a++) {
    if (fabs(d[a]) < 1e-15) {
      if (o[a] < b->min[a] || o[a] > b->max[a]) return false;
      continue;
    }
    double t1 = (b->min[a] - o[a]) / d[a], t2 = (b->max[a] - o[a]) / d[a];
    if (t1 > t2) {
      double s = t1;
      t1 = t2, t2 = s;
    }
    if (t1 > t_near) t_near = t1, axis = a;
    if (t2 < t_far) t_far = t2;
  }
  if (!(t_near <= t_far) || t_far <= 1e-9 || t_near < 0 || axis < 0) return false;
  *t = t_near;
  *face = 2 * axis + (d[axis] > 0 ? 1 : 0); /* entering through the min side is the -axis face */
  if (*face == 5) return false;              /* the bottom face lies on the table */
  return true;
}

static const double face_normals[5][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};

/* Each face sees the environment above the table and the lit table below the horizon. */
static void face_irradiance(env_state *st, const material *table) {
  const ar_image *m = &st->map;
  memset(st->box_face_irradiance, 0, sizeof st->box_face_irradiance);
  for (int v = 0; v < m->height; v++) {
    double domega = ar_latlong_texel_solid_angle(m->width, m->height, v);
    for (int u = 0; u < m->width; u++) {
      double d[3], L[3];
      ar_latlong_direction(m->width, m->height, u, v, d);
      const float *px = ar_image_at(m, u, v);
      for (int c = 0; c < 3; c++)
        L[c] = d[2] >= 0 ? px[c] : table->rho_d[c] / M_PI * st->table_irradiance[c];
      for (int f = 0; f < 5; f++) {
        double cosine = d[0] * face_normals[f][0] + d[1] * face_normals[f][1] + d[2] * face_normals[f][2];
        if (cosine <= 0) continue;
        for (int c = 0; c < 3; c++) st->box_face_irradiance[f][c] += L[c] * cosine * domega;
      }
    }
  }
}

/* Sine of the highest elevation at which the box can be seen from table point p. */
static double box_top_sine(const box *b, const double p[3]) {
  double dx = fmax(0, fmax(b->min[0] - p[0], p[0] - b->max[0]));
  double dy = fmax(0, fmax(b->min[1] - p[1], p[1] - b->max[1]));
  double dist = hypot(dx, dy), h = b->max[2];
  return dist > 0 ? h / sqrt(h * h + dist * dist) : 1;
}

typedef struct small_env {
  int w, h;
  double (*rgb)[3], (*dir)[3], *domega; /* upper half only, row-major, rows from the zenith */
} small_env;

static int downsample(const ar_image *bg, small_env *s) {
  s->w = bg->width / GRID_ENV_DS, s->h = bg->height / GRID_ENV_DS;
  int n = s->w * s->h / 2;
  s->rgb = calloc((size_t)n, sizeof *s->rgb);
  s->dir = calloc((size_t)n, sizeof *s->dir);
  s->domega = calloc((size_t)n, sizeof *s->domega);
  if (!s->rgb || !s->dir || !s->domega) return AR_ENOMEM;
  for (int v = 0; v < s->h / 2; v++)
    for (int u = 0; u < s->w; u++) {
      int k = v * s->w + u;
      double wsum = 0;
      for (int b = 0; b < GRID_ENV_DS; b++) {
        double w = ar_latlong_texel_solid_angle(bg->width, bg->height, v * GRID_ENV_DS + b);
        for (int a = 0; a < GRID_ENV_DS; a++) {
          const float *px = ar_image_at(bg, u * GRID_ENV_DS + a, v * GRID_ENV_DS + b);
          for (int c = 0; c < 3; c++) s->rgb[k][c] += px[c] * w;
          wsum += w;
        }
      }
      for (int c = 0; c < 3; c++) s->rgb[k][c] /= wsum;
      ar_latlong_direction(s->w, s->h, u, v, s->dir[k]);
      s->domega[k] = ar_latlong_texel_solid_angle(s->w, s->h, v);
    }
  return AR_OK;
}

static void free_small(small_env *s) {
  free(s->rgb);
  free(s->dir);
  free(s->domega);
}

/* Irradiance the box removes at p: sky it hides, minus its faces' light sent instead. */
static void grid_point(const env_state *st, const box *b, const small_env *s, const double p[3],
                       float out[3]) {
  double sin_top = box_top_sine(b, p), sum[3] = {0};
  for (int v = s->h / 2 - 1; v >= 0; v--) { /* from the horizon up */
    if (s->dir[v * s->w][2] > sin_top + 0.1) break;
    for (int u = 0; u < s->w; u++) {
      int k = v * s->w + u, face;
      double t;
      if (!box_hit(b, p, s->dir[k], &t, &face)) continue;
      double w = s->dir[k][2] * s->domega[k];
      for (int c = 0; c < 3; c++)
        sum[c] += (s->rgb[k][c] - b->albedo[c] / M_PI * st->box_face_irradiance[face][c]) * w;
    }
  }
  for (int c = 0; c < 3; c++) out[c] = (float)sum[c];
}

/* Directions with density (n + 1) / (2 pi) cos^n(angle to +z), on a 16 x 16 stratified grid. */
static void lobe_samples(env_state *st, double n) {
  int side = 16;
  for (int j = 0; j < side; j++)
    for (int i = 0; i < side; i++) {
      double u1 = (j + 0.5) / side, u2 = (i + 0.5 + 0.5 * (j % 2)) / side;
      double c = pow(u1, 1 / (n + 1)), s = sqrt(fmax(0, 1 - c * c)), phi = 2 * M_PI * u2;
      double *d = st->lobe[j * side + i];
      d[0] = s * cos(phi), d[1] = s * sin(phi), d[2] = c;
      if (j == 0 && i == 0) st->lobe_cos_max = c;
    }
}

/* False when no direction within the lobe's cone about r can reach the box from p. */
static bool lobe_may_hit(const env_state *st, const box *b, const double p[3], const double r[3]) {
  double c[3], half[3], dist2 = 0, radius2 = 0;
  for (int i = 0; i < 3; i++) {
    c[i] = (b->min[i] + b->max[i]) / 2 - p[i];
    half[i] = (b->max[i] - b->min[i]) / 2;
    dist2 += c[i] * c[i], radius2 += half[i] * half[i];
  }
  if (dist2 <= radius2) return true;
  double dist = sqrt(dist2), to_box = acos(fmin(1, (c[0] * r[0] + c[1] * r[1] + c[2] * r[2]) / dist));
  return to_box - asin(sqrt(radius2) / dist) < acos(st->lobe_cos_max) + 0.01;
}

int box_prepare(env_state *st, const box *b, const ar_image *background, const material *table) {
  face_irradiance(st, table);
  lobe_samples(st, table->n);
  shadow_grid *g = &st->shadow;
  double margin = 3 * b->max[2];
  g->step = GRID_STEP;
  g->origin[0] = b->min[0] - margin, g->origin[1] = b->min[1] - margin;
  g->nx = (int)ceil((b->max[0] - b->min[0] + 2 * margin) / g->step) + 1;
  g->ny = (int)ceil((b->max[1] - b->min[1] + 2 * margin) / g->step) + 1;
  g->delta = calloc((size_t)g->nx * (size_t)g->ny * 3, sizeof *g->delta);
  small_env s = {0};
  int rc = g->delta ? downsample(background, &s) : AR_ENOMEM;
  if (!rc) {
#pragma omp parallel for schedule(dynamic, 4)
    for (int j = 0; j < g->ny; j++)
      for (int i = 0; i < g->nx; i++) {
        double p[3] = {g->origin[0] + i * g->step, g->origin[1] + j * g->step, 0};
        grid_point(st, b, &s, p, &g->delta[3 * ((size_t)j * g->nx + i)]);
      }
  }
  free_small(&s);
  return rc;
}

void box_free(env_state *st) {
  free(st->shadow.delta);
  st->shadow.delta = NULL;
}

/* The fraction of disc k hidden by the box from p: 0 or 1 far from its outline, sampled near it. */
static double disc_hidden(const env_state *st, const box *b, int k, const double p[3]) {
  box grown = *b, shrunk = *b;
  for (int a = 0; a < 3; a++) {
    grown.min[a] -= DISC_MARGIN, grown.max[a] += DISC_MARGIN;
    shrunk.min[a] += DISC_MARGIN, shrunk.max[a] -= DISC_MARGIN;
  }
  grown.min[2] = shrunk.min[2] = 0;
  double t;
  int face;
  if (!box_hit(&grown, p, st->discs[k].dir, &t, &face) && !(grown.min[0] <= p[0] && p[0] <= grown.max[0] &&
                                                            grown.min[1] <= p[1] && p[1] <= grown.max[1]))
    return 0;
  bool inner = shrunk.min[0] < shrunk.max[0] && shrunk.min[1] < shrunk.max[1] && shrunk.min[2] < shrunk.max[2];
  if (inner && box_hit(&shrunk, p, st->discs[k].dir, &t, &face)) return 1;
  int hidden = 0;
  for (int s = 0; s < DISC_SAMPLES; s++) hidden += box_hit(b, p, st->disc_samples[k][s], &t, &face);
  return (double)hidden / DISC_SAMPLES;
}

void box_table_irradiance(const env_state *st, const box *b, const double p[3], double E[3]) {
  for (int c = 0; c < 3; c++) E[c] = st->table_irradiance[c];
  const shadow_grid *g = &st->shadow;
  double fx = (p[0] - g->origin[0]) / g->step, fy = (p[1] - g->origin[1]) / g->step;
  if (!g->delta || fx < 0 || fy < 0 || fx >= g->nx - 1 || fy >= g->ny - 1) return;
  int i = (int)fx, j = (int)fy;
  double tx = fx - i, ty = fy - j;
  const float *d00 = &g->delta[3 * ((size_t)j * g->nx + i)], *d10 = d00 + 3;
  const float *d01 = d00 + 3 * g->nx, *d11 = d01 + 3;
  for (int c = 0; c < 3; c++)
    E[c] -= (1 - tx) * (1 - ty) * d00[c] + tx * (1 - ty) * d10[c] + (1 - tx) * ty * d01[c] + tx * ty * d11[c];
  for (int k = 0; k < st->n_discs; k++) {
    double hidden = disc_hidden(st, b, k, p);
    if (hidden <= 0) continue;
    const synth_light *l = &st->lights[k];
    double cosine = fmax(0, st->discs[k].dir[2]);
    for (int c = 0; c < 3; c++) E[c] -= hidden * l->radiance[c] * l->solid_angle * cosine;
  }
  for (int c = 0; c < 3; c++) E[c] = fmax(0, E[c]);
}

void box_table_specular(const env_state *st, const box *b, const material *m, const double p[3],
                        const double r[3], double spec[3]) {
  env_table_specular(st, r, spec);
  const shadow_grid *g = &st->shadow;
  double fx = (p[0] - g->origin[0]) / g->step, fy = (p[1] - g->origin[1]) / g->step;
  if (!g->delta || m->rho_s <= 0 || fx < 0 || fy < 0 || fx >= g->nx - 1 || fy >= g->ny - 1 ||
      !lobe_may_hit(st, b, p, r))
    return;
  /* A frame about r; each lobe sample carries f_s cos / pdf = rho_s (n + 2) / (n + 1) cos(theta). */
  double u[3], v[3], a[3] = {fabs(r[0]) < 0.9 ? 1 : 0, fabs(r[0]) < 0.9 ? 0 : 1, 0};
  u[0] = r[1] * a[2] - r[2] * a[1], u[1] = r[2] * a[0] - r[0] * a[2], u[2] = r[0] * a[1] - r[1] * a[0];
  double un = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
  for (int i = 0; i < 3; i++) u[i] /= un;
  v[0] = r[1] * u[2] - r[2] * u[1], v[1] = r[2] * u[0] - r[0] * u[2], v[2] = r[0] * u[1] - r[1] * u[0];
  double weight = m->rho_s * (m->n + 2) / (m->n + 1) / LOBE_SAMPLES, lost[3] = {0};
  for (int s = 0; s < LOBE_SAMPLES; s++) {
    const double *l = st->lobe[s];
    double d[3], t, L[3];
    int face;
    for (int i = 0; i < 3; i++) d[i] = l[0] * u[i] + l[1] * v[i] + l[2] * r[i];
    if (d[2] <= 0 || !box_hit(b, p, d, &t, &face)) continue;
    env_lookup(st, d, L);
    for (int c = 0; c < 3; c++)
      lost[c] += weight * d[2] * (L[c] - b->albedo[c] / M_PI * st->box_face_irradiance[face][c]);
  }
  for (int c = 0; c < 3; c++) spec[c] = fmax(0, spec[c] - lost[c]);
}
