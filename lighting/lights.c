/* Dominant lights: bright regions of the environment (above a multiple of its mean), connected on
 * the sphere, taken out of the environment over their local background, placed on the scene
 * model, and weighed by their share of the irradiance. */
#include "arlighting.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX_COMPONENTS 4096

typedef struct component {
  int root;
  double omega, power_luma, weighted_dir[3], sum[3]; /* over its pixels: sr, luma x sr, ..., L x sr */
  double ring_omega, ring_sum[3];                    /* the dim pixels around it */
  double excess[3]; /* sum of max(0, L - background) x sr: exactly what the residual loses */
} component;

struct ar_light_extractor {
  int width, height;
  int *parent;   /* union-find over pixels; -1 for dim pixels */
  int *label;    /* component index of a bright pixel, -1 else */
  component comps[MAX_COMPONENTS];
};

int ar_light_extractor_create(ar_light_extractor **out, int width, int height) {
  *out = NULL;
  if (width < 1 || height < 1 || (size_t)width * height > (1u << 26)) return AR_EINVAL;
  ar_light_extractor *x = calloc(1, sizeof *x);
  if (!x) return AR_ENOMEM;
  x->width = width, x->height = height;
  x->parent = malloc(sizeof(int) * (size_t)width * height);
  x->label = malloc(sizeof(int) * (size_t)width * height);
  if (!x->parent || !x->label) {
    ar_light_extractor_destroy(x);
    return AR_ENOMEM;
  }
  *out = x;
  return AR_OK;
}

void ar_light_extractor_destroy(ar_light_extractor *x) {
  if (!x) return;
  free(x->parent);
  free(x->label);
  free(x);
}

/* A sample's direction and solid angle (0: not part of the environment). */
static double sample(const ar_env_view *env, int u, int v, double d[3]) {
  if (env->probe) {
    float f[3];
    double omega = ar_probe_map_pixel(env->probe, u, v, f);
    d[0] = f[0], d[1] = f[1], d[2] = f[2];
    return omega;
  }
  ar_latlong_direction(env->radiance->width, env->radiance->height, u, v, d);
  return ar_latlong_texel_solid_angle(env->radiance->width, env->radiance->height, v);
}

static bool usable(const float *px) {
  return isfinite(px[0]) && isfinite(px[1]) && isfinite(px[2]) && px[0] >= 0 && px[1] >= 0 && px[2] >= 0;
}

static double luma(const float *px) { return 0.2126 * px[0] + 0.7152 * px[1] + 0.0722 * px[2]; }

static int find(int *parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

static void unite(int *parent, int a, int b) {
  if (parent[a] < 0 || parent[b] < 0) return;
  a = find(parent, a), b = find(parent, b);
  if (a != b) parent[a < b ? b : a] = a < b ? a : b;
}

/* Marks bright samples and joins neighbours; a lat-long map wraps in azimuth and across the poles. */
static double mark_bright(ar_light_extractor *x, const ar_env_view *env, double factor) {
  int w = x->width, h = x->height;
  double sum = 0, omega_sum = 0, d[3];
  for (int v = 0; v < h; v++)
    for (int u = 0; u < w; u++) {
      const float *px = ar_image_at(env->radiance, u, v);
      double omega = sample(env, u, v, d);
      if (omega > 0 && usable(px)) sum += luma(px) * omega, omega_sum += omega;
    }
  double threshold = omega_sum > 0 ? factor * sum / omega_sum : INFINITY;
  for (int v = 0; v < h; v++)
    for (int u = 0; u < w; u++) {
      int i = v * w + u;
      const float *px = ar_image_at(env->radiance, u, v);
      x->parent[i] = sample(env, u, v, d) > 0 && usable(px) && luma(px) > threshold ? i : -1;
    }
  bool wrap = env->probe == NULL;
  for (int v = 0; v < h; v++)
    for (int u = 0; u < w; u++) {
      int i = v * w + u;
      if (u + 1 < w) unite(x->parent, i, i + 1);
      else if (wrap) unite(x->parent, i, v * w);
      if (v + 1 < h) unite(x->parent, i, i + w);
      if (wrap && (v == 0 || v == h - 1) && u < w / 2) unite(x->parent, i, v * w + u + w / 2);
    }
  return threshold;
}

/* One component per root, with its sums; returns the count. */
static int collect(ar_light_extractor *x, const ar_env_view *env) {
  int n = 0, w = x->width, h = x->height;
  for (int i = 0; i < w * h; i++) x->label[i] = -1;
  for (int i = 0; i < w * h; i++) {
    if (x->parent[i] < 0) continue;
    int root = find(x->parent, i);
    if (x->label[root] < 0) {
      if (n == MAX_COMPONENTS) continue; /* so many: the rest stay in the SH */
      memset(&x->comps[n], 0, sizeof x->comps[n]);
      x->comps[n].root = root;
      x->label[root] = n++;
    }
    x->label[i] = x->label[root];
  }
  for (int i = 0; i < w * h; i++) {
    if (x->label[i] < 0) continue;
    component *c = &x->comps[x->label[i]];
    double d[3], omega = sample(env, i % w, i / w, d);
    const float *px = ar_image_at(env->radiance, i % w, i / w);
    double y = luma(px);
    c->omega += omega;
    c->power_luma += y * omega;
    for (int k = 0; k < 3; k++) c->weighted_dir[k] += y * omega * d[k], c->sum[k] += px[k] * omega;
  }
  return n;
}

/* The dim samples bordering a component: its local background. */
static void ring(ar_light_extractor *x, const ar_env_view *env, int comp) {
  int w = x->width, h = x->height;
  component *c = &x->comps[comp];
  bool wrap = env->probe == NULL;
  for (int i = 0; i < w * h; i++) {
    if (x->label[i] != comp) continue;
    int u = i % w, v = i / w;
    int nb[4][2] = {{u - 1, v}, {u + 1, v}, {u, v - 1}, {u, v + 1}};
    for (int k = 0; k < 4; k++) {
      int nu = nb[k][0], nv = nb[k][1];
      if (wrap) nu = (nu + w) % w;
      if (nu < 0 || nv < 0 || nu >= w || nv >= h) continue;
      int j = nv * w + nu;
      if (x->parent[j] >= 0) continue;
      double d[3], omega = sample(env, nu, nv, d);
      const float *px = ar_image_at(env->radiance, nu, nv);
      if (omega <= 0 || !usable(px)) continue;
      c->ring_omega += omega;
      for (int q = 0; q < 3; q++) c->ring_sum[q] += px[q] * omega;
    }
  }
}

static double background(const component *c, int k) {
  return c->ring_omega > 0 ? c->ring_sum[k] / c->ring_omega : 0;
}

/* The energy above the background, per channel, as the residual will lose it. */
static void excess(ar_light_extractor *x, const ar_env_view *env, int comp) {
  component *c = &x->comps[comp];
  for (int i = 0; i < x->width * x->height; i++) {
    if (x->label[i] != comp) continue;
    double d[3], omega = sample(env, i % x->width, i / x->width, d);
    const float *px = ar_image_at(env->radiance, i % x->width, i / x->width);
    for (int k = 0; k < 3; k++) c->excess[k] += fmax(0, px[k] - (float)background(c, k)) * omega;
  }
}

static int by_power(const void *a, const void *b) {
  double pa = ((const component *)a)->power_luma, pb = ((const component *)b)->power_luma;
  return (pa < pb) - (pa > pb);
}

/* Where the light's centroid ray meets the scene model, and the area its samples cover there. */
static void place(ar_light *l, const ar_scene_model *s, const ar_light_extractor *x,
                  const ar_env_view *env, int comp) {
  l->placed = false;
  const double *o = s->origin;
  double t = INFINITY;
  if (s->kind == AR_SCENE_CEILING && l->dir[2] > 1e-6) t = (s->ceiling_z - o[2]) / l->dir[2];
  if (s->kind == AR_SCENE_ROOM)
    for (int a = 0; a < 3; a++) {
      if (fabs(l->dir[a]) < 1e-12) continue;
      double wall = l->dir[a] > 0 ? s->room_max[a] : s->room_min[a];
      t = fmin(t, (wall - o[a]) / l->dir[a]);
    }
  if (!(t > 0 && isfinite(t))) return;
  for (int k = 0; k < 3; k++) l->position[k] = o[k] + t * l->dir[k];
  /* Each sample covers omega r^2 / cos on the surface hit by its own ray (the plane or wall the
   * centroid ray hits). */
  int axis = 2;
  if (s->kind == AR_SCENE_ROOM)
    for (int a = 0; a < 3; a++)
      if (fabs(l->position[a] - s->room_max[a]) < 1e-9 || fabs(l->position[a] - s->room_min[a]) < 1e-9) axis = a;
  double plane = l->position[axis], area = 0;
  for (int i = 0; i < x->width * x->height; i++) {
    if (x->label[i] != comp) continue;
    double d[3], omega = sample(env, i % x->width, i / x->width, d);
    if (fabs(d[axis]) < 1e-6) continue;
    double r = (plane - o[axis]) / d[axis];
    if (r > 0) area += omega * r * r / fabs(d[axis]);
  }
  l->area = area;
  l->placed = true;
}

static void fill_light(ar_light *l, const component *c) {
  double n = sqrt(c->weighted_dir[0] * c->weighted_dir[0] + c->weighted_dir[1] * c->weighted_dir[1] +
                  c->weighted_dir[2] * c->weighted_dir[2]);
  l->id = -1;
  l->solid_angle = c->omega;
  for (int k = 0; k < 3; k++) {
    l->dir[k] = n > 0 ? c->weighted_dir[k] / n : 0;
    l->power[k] = c->excess[k];
    l->radiance[k] = c->omega > 0 ? l->power[k] / c->omega : 0;
  }
}

/* Writes the residual: lights replaced by their background (other samples copied). */
static void write_residual(const ar_light_extractor *x, const ar_env_view *env, const int *chosen,
                           int n_chosen, ar_image *residual) {
  for (int v = 0; v < x->height; v++)
    memcpy(ar_image_at(residual, 0, v), ar_image_at(env->radiance, 0, v), (size_t)x->width * 3 * sizeof(float));
  for (int i = 0; i < x->width * x->height; i++) {
    int comp = x->label[i];
    bool taken = false;
    for (int k = 0; k < n_chosen; k++) taken |= chosen[k] == comp;
    if (comp < 0 || !taken) continue;
    const component *c = &x->comps[comp];
    const float *src = ar_image_at(env->radiance, i % x->width, i / x->width);
    float *px = ar_image_at(residual, i % x->width, i / x->width);
    for (int k = 0; k < 3; k++) px[k] = fminf(src[k], (float)background(c, k)); /* light part >= 0 */
  }
}

/* The environment's irradiance at an upward normal, and its integral of radiance. */
static void totals(const ar_env_view *env, double *E_up, double *integral) {
  *E_up = *integral = 0;
  for (int v = 0; v < env->radiance->height; v++)
    for (int u = 0; u < env->radiance->width; u++) {
      double d[3], omega = sample(env, u, v, d);
      const float *px = ar_image_at(env->radiance, u, v);
      if (omega <= 0 || !usable(px)) continue;
      double y = luma(px);
      *integral += y * omega;
      if (d[2] > 0) *E_up += y * omega * d[2];
    }
}

int ar_lights_extract(ar_light_extractor *x, const ar_env_view *env, const ar_light_options *opt,
                      ar_light *lights, int *n_lights, ar_image *residual) {
  *n_lights = 0;
  if (!x || !env || !env->radiance || env->radiance->format != AR_PIX_RGBF ||
      env->radiance->width != x->width || env->radiance->height != x->height ||
      (residual && (residual->format != AR_PIX_RGBF || residual->width != x->width || residual->height != x->height)))
    return AR_EINVAL;
  ar_light_options o = opt ? *opt : (ar_light_options){0};
  double factor = o.threshold > 0 ? o.threshold : 20, min_share = o.min_share > 0 ? o.min_share : 0.05;
  int max_lights = o.max_lights > 0 ? (o.max_lights < AR_MAX_LIGHTS ? o.max_lights : AR_MAX_LIGHTS) : 4;
  mark_bright(x, env, factor);
  int n = collect(x, env);
  /* the brightest first; labels are re-pointed after sorting */
  qsort(x->comps, (size_t)n, sizeof *x->comps, by_power);
  for (int c = 0; c < n; c++) x->label[x->comps[c].root] = c;
  for (int i = 0; i < x->width * x->height; i++)
    if (x->parent[i] >= 0 && x->label[i] >= 0) x->label[i] = x->label[find(x->parent, i)];
  double E_up, integral;
  totals(env, &E_up, &integral);
  int chosen[AR_MAX_LIGHTS], k = 0;
  for (int c = 0; c < n && k < max_lights; c++) {
    ring(x, env, c);
    excess(x, env, c);
    ar_light l;
    fill_light(&l, &x->comps[c]);
    double luma_power = 0.2126 * l.power[0] + 0.7152 * l.power[1] + 0.0722 * l.power[2];
    l.share = E_up > 0 ? luma_power * fmax(0, l.dir[2]) / E_up : 0;
    if (l.share < min_share) continue;
    l.shadow_physical = l.share;
    l.shadow_paper = integral > 0 ? fmin(1, luma_power / integral) : 0;
    place(&l, &o.scene, x, env, c);
    lights[k] = l;
    chosen[k++] = c;
  }
  *n_lights = k;
  if (residual) write_residual(x, env, chosen, k, residual);
  return AR_OK;
}

/* >>over time --------------------------------------------------------------------------------- */

static double angle_between(const double a[3], const double b[3]) {
  double c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  return acos(c > 1 ? 1 : (c < -1 ? -1 : c));
}

void ar_light_track(ar_light_tracker *t, ar_light *lights, int n, ar_light_events *ev) {
  memset(ev, 0, sizeof *ev);
  double limit = (t->match_deg > 0 ? t->match_deg : 10) * M_PI / 180;
  bool used[AR_MAX_LIGHTS] = {false};
  for (int i = 0; i < n; i++) {
    int best = -1;
    double best_angle = limit;
    for (int j = 0; j < t->n; j++) {
      double a = angle_between(lights[i].dir, t->last[j].dir);
      if (!used[j] && a <= best_angle) best = j, best_angle = a;
    }
    if (best >= 0) {
      used[best] = true;
      lights[i].id = t->last[best].id;
    } else {
      lights[i].id = t->next_id++;
      ev->appeared_ids[ev->appeared++] = lights[i].id;
    }
  }
  for (int j = 0; j < t->n; j++)
    if (!used[j]) ev->vanished_ids[ev->vanished++] = t->last[j].id;
  t->n = n;
  memcpy(t->last, lights, sizeof *lights * (size_t)n);
}

bool ar_sh_filter_update(ar_sh_filter *f, const ar_sh *m, bool lights_changed, ar_sh *out) {
  double alpha = f->alpha > 0 ? f->alpha : 0.3, jump = f->jump > 0 ? f->jump : 0.15;
  bool reset = !f->primed || lights_changed || f->state.order != m->order;
  for (int c = 0; c < 3 && !reset; c++) {
    double ref = fmax(fabs(f->state.c[0][c]), 1e-12);
    reset = fabs(m->c[0][c] - f->state.c[0][c]) / ref > jump;
  }
  if (reset) {
    f->state = *m;
    f->primed = true;
  } else {
    for (int i = 0; i < ar_sh_count(m->order); i++)
      for (int c = 0; c < 3; c++) f->state.c[i][c] += alpha * (m->c[i][c] - f->state.c[i][c]);
  }
  *out = f->state;
  return reset;
}
