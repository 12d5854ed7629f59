/* Dominant lights: bright regions of the environment (above a multiple of its mean), connected on
 * the sphere, taken out of the environment over their local background, placed on the scene
 * model, and weighed by their share of the irradiance. Two passes over the samples; the rest works
 * on the list of bright samples only. */
#include "arlighting.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX_COMPONENTS 4096

typedef struct component {
  int root;
  double omega, power_luma, weighted_dir[3], sum[3]; /* over its samples: sr, luma x sr, ..., L x sr */
  double ring_omega, ring_sum[3];                    /* the dim samples around it */
  double excess[3]; /* sum of max(0, L - background) x sr: exactly what the residual loses */
} component;

struct ar_light_extractor {
  int width, height;
  float *latlong_dir, *latlong_omega; /* a lat-long map's directions and solid angles */
  int *parent;                        /* union-find over samples; -1 for dim samples */
  int *label;                         /* component of a bright sample */
  int *bright;                        /* the bright samples' indices */
  int n_bright;
  int n_chosen, chosen[AR_MAX_LIGHTS]; /* the components the last call took out */
  component comps[MAX_COMPONENTS];
};

int ar_light_extractor_create(ar_light_extractor **out, int width, int height) {
  *out = NULL;
  if (width < 1 || height < 1 || (size_t)width * height > (1u << 26)) return AR_EINVAL;
  ar_light_extractor *x = calloc(1, sizeof *x);
  if (!x) return AR_ENOMEM;
  size_t n = (size_t)width * height;
  x->width = width, x->height = height;
  x->parent = malloc(sizeof(int) * n);
  x->label = malloc(sizeof(int) * n);
  x->bright = malloc(sizeof(int) * n);
  x->latlong_dir = malloc(sizeof(float) * 3 * n);
  x->latlong_omega = malloc(sizeof(float) * n);
  if (!x->parent || !x->label || !x->bright || !x->latlong_dir || !x->latlong_omega) {
    ar_light_extractor_destroy(x);
    return AR_ENOMEM;
  }
  for (int v = 0; v < height; v++)
    for (int u = 0; u < width; u++) {
      double d[3];
      size_t i = (size_t)v * width + u;
      ar_latlong_direction(width, height, u, v, d);
      for (int k = 0; k < 3; k++) x->latlong_dir[3 * i + k] = (float)d[k];
      x->latlong_omega[i] = (float)ar_latlong_texel_solid_angle(width, height, v);
    }
  *out = x;
  return AR_OK;
}

void ar_light_extractor_destroy(ar_light_extractor *x) {
  if (!x) return;
  free(x->parent);
  free(x->label);
  free(x->bright);
  free(x->latlong_dir);
  free(x->latlong_omega);
  free(x);
}

/* The samples' geometry for this environment. */
typedef struct geometry {
  const float *dir, *omega;
  const float *radiance; /* row-major RGB, stride in floats */
  size_t stride;
  bool wrap; /* lat-long: neighbours across the azimuth seam and the poles */
} geometry;

static geometry geometry_of(const ar_light_extractor *x, const ar_env_view *env) {
  geometry g = {.dir = x->latlong_dir, .omega = x->latlong_omega, .wrap = env->probe == NULL,
                .radiance = env->radiance->data, .stride = env->radiance->stride / sizeof(float)};
  if (env->probe) ar_probe_map_arrays(env->probe, &g.dir, &g.omega);
  return g;
}

static const float *px_at(const geometry *g, int w, int i) {
  return g->radiance + (size_t)(i / w) * g->stride + (size_t)(i % w) * 3;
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

typedef struct totals {
  double threshold, E_up, integral; /* luminance: bright level, irradiance at +z, integral */
} totals;

/* Pass 1: the mean, the irradiance at an upward normal and the integral of luminance. */
static totals measure(const ar_light_extractor *x, const geometry *g, double factor) {
  totals t = {0};
  double omega_sum = 0;
  for (int i = 0; i < x->width * x->height; i++) {
    const float *px = px_at(g, x->width, i);
    double om = g->omega[i];
    if (om <= 0 || !usable(px)) continue;
    double y = luma(px) * om;
    t.integral += y;
    omega_sum += om;
    if (g->dir[3 * i + 2] > 0) t.E_up += y * g->dir[3 * i + 2];
  }
  t.threshold = omega_sum > 0 ? factor * t.integral / omega_sum : INFINITY;
  return t;
}

/* Pass 2: bright samples marked and joined to their left and upper neighbours as the scan goes. */
static void mark_and_join(ar_light_extractor *x, const geometry *g, double threshold) {
  int w = x->width, h = x->height;
  x->n_bright = 0;
  for (int v = 0; v < h; v++) {
    for (int u = 0; u < w; u++) {
      int i = v * w + u;
      const float *px = px_at(g, w, i);
      bool bright = g->omega[i] > 0 && usable(px) && luma(px) > threshold;
      x->parent[i] = bright ? i : -1;
      if (!bright) continue;
      x->bright[x->n_bright++] = i;
      if (u > 0) unite(x->parent, i, i - 1);
      if (v > 0) unite(x->parent, i, i - w);
    }
    if (g->wrap) unite(x->parent, v * w, v * w + w - 1);
  }
  if (g->wrap) /* across the poles: texel u touches texel u + w/2 in the first and last rows */
    for (int u = 0; u < w / 2; u++) {
      unite(x->parent, u, u + w / 2);
      unite(x->parent, (h - 1) * w + u, (h - 1) * w + u + w / 2);
    }
}

/* One component per root, with its sums; returns the count. */
static int collect(ar_light_extractor *x, const geometry *g) {
  int n = 0;
  for (int b = 0; b < x->n_bright; b++) x->label[x->bright[b]] = -1;
  for (int b = 0; b < x->n_bright; b++) {
    int i = x->bright[b], root = find(x->parent, i);
    if (x->label[root] < 0) {
      if (n == MAX_COMPONENTS) continue; /* so many: the rest stay in the SH */
      memset(&x->comps[n], 0, sizeof x->comps[n]);
      x->comps[n].root = root;
      x->label[root] = n++;
    }
    x->label[i] = x->label[root];
  }
  for (int b = 0; b < x->n_bright; b++) {
    int i = x->bright[b];
    if (x->label[i] < 0) continue;
    component *c = &x->comps[x->label[i]];
    const float *px = px_at(g, x->width, i), *d = &g->dir[3 * i];
    double om = g->omega[i], y = luma(px);
    c->omega += om;
    c->power_luma += y * om;
    for (int k = 0; k < 3; k++) c->weighted_dir[k] += y * om * d[k], c->sum[k] += px[k] * om;
  }
  return n;
}

static double background(const component *c, int k) {
  return c->ring_omega > 0 ? c->ring_sum[k] / c->ring_omega : 0;
}

/* The dim samples two beyond a component's border (its local background), then its energy above them. */
static void ring_and_excess(ar_light_extractor *x, const geometry *g, int comp) {
  int w = x->width, h = x->height;
  component *c = &x->comps[comp];
  for (int b = 0; b < x->n_bright; b++) {
    int i = x->bright[b];
    if (x->label[i] != comp) continue;
    int u = i % w, v = i / w;
    /* two samples out: the one beside the component is often its blurred edge (part light, part
     * background), which would take the light's energy for background */
    int step[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
    for (int k = 0; k < 4; k++) {
      int eu = g->wrap ? (u + step[k][0] + w) % w : u + step[k][0], ev = v + step[k][1];
      int nu = g->wrap ? (u + 2 * step[k][0] + 2 * w) % w : u + 2 * step[k][0], nv = v + 2 * step[k][1];
      if (nu < 0 || nv < 0 || nu >= w || nv >= h || eu < 0 || eu >= w) continue;
      int j = nv * w + nu, e = ev * w + eu;
      const float *px = px_at(g, w, j);
      if (x->parent[e] >= 0 || x->parent[j] >= 0 || g->omega[j] <= 0 || !usable(px)) continue;
      c->ring_omega += g->omega[j];
      for (int q = 0; q < 3; q++) c->ring_sum[q] += px[q] * g->omega[j];
    }
  }
  for (int b = 0; b < x->n_bright; b++) {
    int i = x->bright[b];
    if (x->label[i] != comp) continue;
    const float *px = px_at(g, w, i);
    for (int k = 0; k < 3; k++) c->excess[k] += fmax(0, px[k] - (float)background(c, k)) * g->omega[i];
  }
}

static int by_power(const void *a, const void *b) {
  double pa = ((const component *)a)->power_luma, pb = ((const component *)b)->power_luma;
  return (pa < pb) - (pa > pb);
}

/* Where the light's centroid ray meets the scene model, and the area its samples cover there. */
static void place(ar_light *l, const ar_scene_model *s, const ar_light_extractor *x, const geometry *g, int comp) {
  l->placed = false;
  const double *o = s->origin;
  double t = INFINITY;
  int axis = 2;
  if (s->kind == AR_SCENE_CEILING && l->dir[2] > 1e-6) t = (s->ceiling_z - o[2]) / l->dir[2];
  if (s->kind == AR_SCENE_ROOM)
    for (int a = 0; a < 3; a++) {
      if (fabs(l->dir[a]) < 1e-12) continue;
      double wall = l->dir[a] > 0 ? s->room_max[a] : s->room_min[a], ta = (wall - o[a]) / l->dir[a];
      if (ta < t) t = ta, axis = a;
    }
  if (!(t > 0 && isfinite(t))) return;
  for (int k = 0; k < 3; k++) l->position[k] = o[k] + t * l->dir[k];
  /* Each sample covers omega r^2 / cos on the plane or wall the centroid ray hits. */
  double plane = l->position[axis], area = 0;
  for (int b = 0; b < x->n_bright; b++) {
    int i = x->bright[b];
    if (x->label[i] != comp) continue;
    const float *d = &g->dir[3 * i];
    if (fabs(d[axis]) < 1e-6) continue;
    double r = (plane - o[axis]) / d[axis];
    if (r > 0) area += g->omega[i] * r * r / fabs(d[axis]);
  }
  l->area = area;
  l->placed = true;
}

static void fill_light(ar_light *l, const component *c) {
  double n = sqrt(c->weighted_dir[0] * c->weighted_dir[0] + c->weighted_dir[1] * c->weighted_dir[1] +
                  c->weighted_dir[2] * c->weighted_dir[2]);
  memset(l, 0, sizeof *l);
  l->id = -1;
  l->solid_angle = c->omega;
  for (int k = 0; k < 3; k++) {
    l->dir[k] = n > 0 ? c->weighted_dir[k] / n : 0;
    l->power[k] = c->excess[k];
    l->radiance[k] = c->omega > 0 ? l->power[k] / c->omega : 0;
  }
}

/* The residual: lights replaced by their background, other samples copied. */
static void write_residual(const ar_light_extractor *x, const ar_env_view *env, const int *chosen,
                           int n_chosen, ar_image *residual) {
  for (int v = 0; v < x->height; v++)
    memcpy(ar_image_at(residual, 0, v), ar_image_at(env->radiance, 0, v), (size_t)x->width * 3 * sizeof(float));
  for (int b = 0; b < x->n_bright; b++) {
    int i = x->bright[b], comp = x->label[i];
    bool taken = false;
    for (int k = 0; k < n_chosen; k++) taken |= chosen[k] == comp;
    if (comp < 0 || !taken) continue;
    const float *src = ar_image_at(env->radiance, i % x->width, i / x->width);
    float *px = ar_image_at(residual, i % x->width, i / x->width);
    for (int k = 0; k < 3; k++) px[k] = fminf(src[k], (float)background(&x->comps[comp], k)); /* light part >= 0 */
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
  double factor = o.threshold > 0 ? o.threshold : AR_LIGHT_THRESHOLD_DEFAULT, min_share = o.min_share > 0 ? o.min_share : 0.05;
  int max_lights = o.max_lights > 0 ? (o.max_lights < AR_MAX_LIGHTS ? o.max_lights : AR_MAX_LIGHTS) : 4;
  geometry g = geometry_of(x, env);
  totals t;
  if (o.environment_sh && o.environment_sh->order >= 2) { /* from the SH: no pass */
    const ar_sh *sh = o.environment_sh;
    static const double up[3] = {0, 0, 1};
    double E[3], L00[3] = {sh->c[0][0], sh->c[0][1], sh->c[0][2]};
    ar_sh_irradiance_any(sh, up, E);
    double coverage = o.coverage > 0 ? o.coverage : 4 * M_PI;
    t.integral = (0.2126 * L00[0] + 0.7152 * L00[1] + 0.0722 * L00[2]) * sqrt(4 * M_PI);
    t.E_up = fmax(0, 0.2126 * E[0] + 0.7152 * E[1] + 0.0722 * E[2]);
    t.threshold = factor * t.integral / coverage;
  } else {
    t = measure(x, &g, factor);
  }
  mark_and_join(x, &g, t.threshold);
  int n = collect(x, &g);
  qsort(x->comps, (size_t)n, sizeof *x->comps, by_power); /* the brightest first */
  for (int c = 0; c < n; c++) x->label[x->comps[c].root] = c;
  for (int b = 0; b < x->n_bright; b++)
    if (x->label[x->bright[b]] >= 0) x->label[x->bright[b]] = x->label[find(x->parent, x->bright[b])];
  int chosen[AR_MAX_LIGHTS], k = 0;
  for (int c = 0; c < n && k < max_lights; c++) {
    ring_and_excess(x, &g, c);
    ar_light l;
    fill_light(&l, &x->comps[c]);
    double luma_power = 0.2126 * l.power[0] + 0.7152 * l.power[1] + 0.0722 * l.power[2];
    l.share = t.E_up > 0 ? luma_power * fmax(0, l.dir[2]) / t.E_up : 0;
    if (l.share < min_share) continue;
    l.shadow_physical = l.share;
    l.shadow_paper = t.integral > 0 ? fmin(1, luma_power / t.integral) : 0;
    place(&l, &o.scene, x, &g, c);
    lights[k] = l;
    chosen[k++] = c;
  }
  *n_lights = k;
  x->n_chosen = k;
  memcpy(x->chosen, chosen, sizeof chosen);
  if (residual) write_residual(x, env, chosen, k, residual);
  return AR_OK;
}

int ar_lights_removed_sh(const ar_light_extractor *x, const ar_env_view *env, int order, ar_sh *out) {
  memset(out, 0, sizeof *out);
  if (!x || !env || order < 0 || order > AR_SH_MAX_ORDER) return AR_EINVAL;
  out->order = order;
  geometry g = geometry_of(x, env);
  double basis[AR_SH_MAX_COEFFS];
  int n = ar_sh_count(order);
  for (int b = 0; b < x->n_bright; b++) {
    int i = x->bright[b], comp = x->label[i];
    bool taken = false;
    for (int k = 0; k < x->n_chosen; k++) taken |= x->chosen[k] == comp;
    if (comp < 0 || !taken) continue;
    const float *px = px_at(&g, x->width, i), *d = &g.dir[3 * i];
    double dir[3] = {d[0], d[1], d[2]}, removed[3];
    for (int k = 0; k < 3; k++) removed[k] = fmax(0, px[k] - (float)background(&x->comps[comp], k)) * g.omega[i];
    ar_sh_eval(order, dir, basis);
    for (int q = 0; q < n; q++)
      for (int k = 0; k < 3; k++) out->c[q][k] += basis[q] * removed[k];
  }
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
