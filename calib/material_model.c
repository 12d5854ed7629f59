/* The table's Phong model on the CPU: samples with their light, the diffuse term and the specular
 * integral S_n tabulated over n, the paper's cost and the Levenberg-Marquardt refinement. */
#include "material_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

double material_grid_x(int k) {
  double lo = log(AR_MATERIAL_N_MIN), hi = log(AR_MATERIAL_N_MAX);
  return lo + (hi - lo) * k / (MATERIAL_N_GRID - 1);
}

/* >>the light as weighted directions ------------------------------------------------------------- */

/* A unit vector's two perpendiculars. */
static void basis(const double d[3], double u[3], double v[3]) {
  double h[3] = {fabs(d[0]) < 0.9 ? 1 : 0, fabs(d[0]) < 0.9 ? 0 : 1, 0};
  u[0] = d[1] * h[2] - d[2] * h[1], u[1] = d[2] * h[0] - d[0] * h[2], u[2] = d[0] * h[1] - d[1] * h[0];
  double n = sqrt(dot3(u, u));
  for (int i = 0; i < 3; i++) u[i] /= n;
  v[0] = d[1] * u[2] - d[2] * u[1], v[1] = d[2] * u[0] - d[0] * u[2], v[2] = d[0] * u[1] - d[1] * u[0];
}

static int add_direction(material_light *L, const double d[3], const double w[3]) {
  if (L->n == L->cap) {
    int cap = L->cap ? 2 * L->cap : 4096;
    double(*dir)[3] = realloc(L->dir, sizeof *dir * (size_t)cap);
    if (!dir) return AR_ENOMEM;
    L->dir = dir;
    double(*pw)[3] = realloc(L->power, sizeof *pw * (size_t)cap);
    if (!pw) return AR_ENOMEM;
    L->power = pw, L->cap = cap;
  }
  memcpy(L->dir[L->n], d, sizeof(double) * 3);
  memcpy(L->power[L->n], w, sizeof(double) * 3);
  L->n++;
  return AR_OK;
}

/* The ambient SH on a lat-long grid of the sphere (negative radiance, the SH's ringing, clamped). */
static int add_ambient(material_light *L, const ar_sh *sh) {
  double Y[AR_SH_MAX_COEFFS];
  for (int v = 0; v < AMBIENT_H; v++) {
    double omega = ar_latlong_texel_solid_angle(AMBIENT_W, AMBIENT_H, v);
    for (int u = 0; u < AMBIENT_W; u++) {
      double d[3], w[3] = {0};
      ar_latlong_direction(AMBIENT_W, AMBIENT_H, u, v, d); /* the texel's centre */
      ar_sh_eval(sh->order, d, Y);
      for (int i = 0; i < ar_sh_count(sh->order); i++)
        for (int c = 0; c < 3; c++) w[c] += sh->c[i][c] * Y[i];
      for (int c = 0; c < 3; c++) w[c] = fmax(0, w[c]) * omega;
      int rc = add_direction(L, d, w);
      if (rc) return rc;
    }
  }
  return AR_OK;
}

/* A light as a disc of its solid angle: DISC_SAMPLES directions on a Vogel spiral, each carrying
 * an equal part of its irradiance at normal incidence. */
static int add_disc(material_light *L, const double dir[3], const double irradiance[3], double solid_angle) {
  double cos_r = 1 - fmin(solid_angle, 2 * M_PI) / (2 * M_PI), u[3], v[3];
  basis(dir, u, v);
  for (int i = 0; i < DISC_SAMPLES; i++) {
    double f = (i + 0.5) / DISC_SAMPLES, ct = 1 - f * (1 - cos_r), st = sqrt(fmax(0, 1 - ct * ct));
    double phi = i * 2.399963229728653, d[3], w[3];
    for (int k = 0; k < 3; k++) d[k] = ct * dir[k] + st * (cos(phi) * u[k] + sin(phi) * v[k]);
    for (int c = 0; c < 3; c++) w[c] = irradiance[c] / DISC_SAMPLES;
    int rc = add_direction(L, d, w);
    if (rc) return rc;
  }
  return AR_OK;
}

int material_light_build(material_light *L, const ar_render_lighting *l) {
  memset(L, 0, sizeof *L);
  int rc = add_ambient(L, &l->sh);
  for (int i = 0; !rc && i < l->n_lights; i++)
    rc = add_disc(L, l->lights[i].dir, l->lights[i].irradiance, fmax(l->lights[i].solid_angle, 1e-6));
  return rc;
}

void material_light_free(material_light *L) {
  free(L->dir);
  free(L->power);
  memset(L, 0, sizeof *L);
}

/* >>one sample's terms ------------------------------------------------------------------------- */

static void reflect(const double n[3], const double v[3], double r[3]) {
  double k = 2 * dot3(n, v);
  for (int i = 0; i < 3; i++) r[i] = k * n[i] - v[i];
}

/* E / pi, and the lobe's weights on nodes of u = sqrt(1 - cos gamma) (fine near the mirror direction). */
static void sample_terms(const material_light *L, const ar_material_sample *s, double diffuse[3],
                         double (*bins)[3]) {
  double r[3];
  reflect(s->normal, s->view, r);
  memset(diffuse, 0, sizeof(double) * 3);
  memset(bins, 0, sizeof(double) * 3 * (MATERIAL_BINS + 1));
  for (int j = 0; j < L->n; j++) {
    double cos_i = dot3(L->dir[j], s->normal);
    if (!(cos_i > 0)) continue;
    for (int c = 0; c < 3; c++) diffuse[c] += L->power[j][c] * cos_i / M_PI;
    double t = dot3(L->dir[j], r);
    if (!(t > 0)) continue;
    double f = sqrt(fmax(0, 1 - t)) * MATERIAL_BINS;
    int k = (int)f;
    if (k >= MATERIAL_BINS) k = MATERIAL_BINS - 1;
    f -= k; /* shared between the two nodes around it: the lobe interpolated linearly in u */
    for (int c = 0; c < 3; c++) {
      bins[k][c] += (1 - f) * L->power[j][c] * cos_i;
      bins[k + 1][c] += f * L->power[j][c] * cos_i;
    }
  }
}

void material_exact(const material_light *L, const ar_material_sample *s, const ar_material *m, double rgb[3]) {
  double r[3], norm = m->specular * (m->exponent + 2) / (2 * M_PI);
  reflect(s->normal, s->view, r);
  rgb[0] = rgb[1] = rgb[2] = 0;
  for (int j = 0; j < L->n; j++) {
    double cos_i = dot3(L->dir[j], s->normal), t = dot3(L->dir[j], r);
    if (!(cos_i > 0)) continue;
    double lobe = t > 0 ? pow(t, m->exponent) : 0;
    for (int c = 0; c < 3; c++) rgb[c] += L->power[j][c] * cos_i * (m->diffuse[c] / M_PI + norm * lobe);
  }
}

void ar_material_render_exact(const ar_render_lighting *lighting, const ar_material_sample *s, const ar_material *m,
                              double rgb[3]) {
  material_light L;
  rgb[0] = rgb[1] = rgb[2] = 0;
  if (!material_light_build(&L, lighting)) material_exact(&L, s, m, rgb);
  material_light_free(&L);
}

/* >>the problem --------------------------------------------------------------------------------- */

static bool unit(const double v[3]) { return fabs(dot3(v, v) - 1) < 1e-6; }

static int check_sample(const ar_material_sample *s, int i, int n_lightings) {
  const char *what = NULL;
  if (s->lighting < 0 || s->lighting >= n_lightings) what = "names a lighting that does not exist";
  else if (!unit(s->normal) || !unit(s->view)) what = "has a normal or view direction that is not a unit vector";
  else if (!(dot3(s->normal, s->view) > 0)) what = "is seen from behind the surface";
  for (int c = 0; !what && c < 3; c++)
    if (!(s->radiance[c] >= 0) || !isfinite(s->radiance[c])) what = "has radiance that is not finite and >= 0";
  if (!what) return AR_OK;
  ar_log(AR_LOG_ERROR, "material: sample %d %s", i, what);
  return AR_EINVAL;
}

/* S_n for the grid of n from the binned lobe weights. */
static void tabulate(const ar_material_problem *p, const double (*bins)[3], double *S) {
  memset(S, 0, sizeof(double) * 3 * MATERIAL_N_GRID);
  for (int k = 0; k <= MATERIAL_BINS; k++) {
    if (bins[k][0] == 0 && bins[k][1] == 0 && bins[k][2] == 0) continue;
    const double *pw = &p->lobe_table[(size_t)k * MATERIAL_N_GRID];
    for (int g = 0; g < MATERIAL_N_GRID; g++)
      for (int c = 0; c < 3; c++) S[3 * g + c] += bins[k][c] * pw[g];
  }
}

static int prepare(ar_material_problem *p, const ar_render_lighting *lightings, int n_lightings) {
  p->lobe_table = malloc(sizeof(double) * (MATERIAL_BINS + 1) * MATERIAL_N_GRID);
  material_light *lights = calloc((size_t)n_lightings, sizeof *lights);
  double(*bins)[3] = malloc(sizeof *bins * (MATERIAL_BINS + 1));
  int rc = p->lobe_table && lights && bins ? AR_OK : AR_ENOMEM;
  for (int k = 0; !rc && k <= MATERIAL_BINS; k++) {
    double u = (double)k / MATERIAL_BINS, t = 1 - u * u;
    for (int g = 0; g < MATERIAL_N_GRID; g++) {
      double n = exp(material_grid_x(g));
      p->lobe_table[(size_t)k * MATERIAL_N_GRID + g] = (n + 2) / (2 * M_PI) * pow(t, n);
    }
  }
  for (int i = 0; !rc && i < n_lightings; i++) {
    rc = ar_render_lighting_validate(&lightings[i]);
    if (rc) ar_log(AR_LOG_ERROR, "material: lighting %d is not valid", i);
    else rc = material_light_build(&lights[i], &lightings[i]);
  }
  for (int i = 0; !rc && i < p->n; i++) {
    sample_terms(&lights[p->samples[i].lighting], &p->samples[i], p->diffuse[i], bins);
    tabulate(p, (const double(*)[3])bins, &p->S[(size_t)i * 3 * MATERIAL_N_GRID]);
  }
  for (int i = 0; lights && i < n_lightings; i++) material_light_free(&lights[i]);
  free(lights);
  free(bins);
  return rc;
}

int ar_material_problem_create(ar_material_problem **out, const ar_material_sample *samples, int n,
                               const ar_render_lighting *lightings, int n_lightings) {
  *out = NULL;
  if (n <= 0 || !samples) {
    ar_log(AR_LOG_ERROR, "material: no samples to fit (every table pixel was left out, or none was seen)");
    return AR_EINVAL;
  }
  for (int i = 0; i < n; i++) {
    int rc = check_sample(&samples[i], i, n_lightings);
    if (rc) return rc;
  }
  ar_material_problem *p = calloc(1, sizeof *p);
  if (!p) return AR_ENOMEM;
  p->n = n;
  p->samples = malloc(sizeof *p->samples * (size_t)n);
  p->diffuse = malloc(sizeof *p->diffuse * (size_t)n);
  p->S = malloc(sizeof(double) * 3 * MATERIAL_N_GRID * (size_t)n);
  int rc = p->samples && p->diffuse && p->S ? AR_OK : AR_ENOMEM;
  if (!rc) {
    memcpy(p->samples, samples, sizeof *samples * (size_t)n);
    rc = prepare(p, lightings, n_lightings);
  }
  double total = 0;
  for (int i = 0; i < n; i++) total += samples[i].radiance[0] + samples[i].radiance[1] + samples[i].radiance[2];
  p->scale = total > 0 ? total / (3.0 * n) : 1;
  if (rc) {
    ar_material_problem_destroy(p);
    return rc;
  }
  *out = p;
  return AR_OK;
}

void ar_material_problem_destroy(ar_material_problem *p) {
  if (!p) return;
  free(p->samples);
  free(p->diffuse);
  free(p->S);
  free(p->lobe_table);
  free(p);
}

int ar_material_problem_samples(const ar_material_problem *p) { return p->n; }

const ar_material_sample *ar_material_problem_sample(const ar_material_problem *p, int i) { return &p->samples[i]; }

/* >>the model ----------------------------------------------------------------------------------- */

/* Catmull-Rom weights (and their derivatives in x) at x = ln n on the grid: the first of four nodes. */
static int grid_weights(double x, double w[4], double dw[4]) {
  double lo = material_grid_x(0), step = material_grid_x(1) - lo, f = (x - lo) / step;
  f = fmin(fmax(f, 0), MATERIAL_N_GRID - 1 - 1e-9);
  int k = (int)f;
  double t = f - k;
  w[0] = ((-t + 2) * t - 1) * t / 2, w[1] = ((3 * t - 5) * t * t + 2) / 2;
  w[2] = ((-3 * t + 4) * t + 1) * t / 2, w[3] = (t - 1) * t * t / 2;
  dw[0] = (-3 * t * t + 4 * t - 1) / 2 / step, dw[1] = (9 * t * t - 10 * t) / 2 / step;
  dw[2] = (-9 * t * t + 8 * t + 1) / 2 / step, dw[3] = (3 * t * t - 2 * t) / 2 / step;
  return k - 1;
}

/* S_n and dS_n / d(ln n) of sample i per channel. */
void material_specular(const ar_material_problem *p, int i, double x, double S[3], double dS[3]) {
  double w[4], dw[4];
  int k0 = grid_weights(x, w, dw);
  const double *row = &p->S[(size_t)i * 3 * MATERIAL_N_GRID];
  for (int c = 0; c < 3; c++) S[c] = dS[c] = 0;
  for (int j = 0; j < 4; j++) {
    int k = k0 + j < 0 ? 0 : (k0 + j >= MATERIAL_N_GRID ? MATERIAL_N_GRID - 1 : k0 + j);
    for (int c = 0; c < 3; c++) S[c] += w[j] * row[3 * k + c], dS[c] += dw[j] * row[3 * k + c];
  }
  for (int c = 0; c < 3; c++) S[c] = fmax(S[c], 0);
}

void ar_material_param_bounds(double lo[AR_MATERIAL_PARAMS], double hi[AR_MATERIAL_PARAMS]) {
  for (int c = 0; c < 4; c++) lo[c] = 0, hi[c] = 1;
  lo[4] = log(AR_MATERIAL_N_MIN), hi[4] = log(AR_MATERIAL_N_MAX);
}

/* Within the bounds, rho_d scaled down where rho_d + rho_s would exceed 1. */
void material_project(double x[AR_MATERIAL_PARAMS]) {
  double lo[AR_MATERIAL_PARAMS], hi[AR_MATERIAL_PARAMS];
  ar_material_param_bounds(lo, hi);
  for (int k = 0; k < AR_MATERIAL_PARAMS; k++) x[k] = isfinite(x[k]) ? fmin(fmax(x[k], lo[k]), hi[k]) : lo[k];
  for (int c = 0; c < 3; c++) x[c] = fmin(x[c], 1 - x[3]);
}

void ar_material_from_params(const double x[AR_MATERIAL_PARAMS], ar_material *m) {
  double y[AR_MATERIAL_PARAMS];
  memcpy(y, x, sizeof y);
  material_project(y);
  *m = (ar_material){.diffuse = {y[0], y[1], y[2]}, .specular = y[3], .exponent = exp(y[4])};
}

void ar_material_to_params(const ar_material *m, double x[AR_MATERIAL_PARAMS]) {
  x[0] = m->diffuse[0], x[1] = m->diffuse[1], x[2] = m->diffuse[2], x[3] = m->specular;
  x[4] = log(fmax(m->exponent, AR_MATERIAL_N_MIN));
  material_project(x);
}

void ar_material_predict(const ar_material_problem *p, int i, const ar_material *m, double rgb[3]) {
  double S[3], dS[3];
  material_specular(p, i, log(fmax(m->exponent, AR_MATERIAL_N_MIN)), S, dS);
  for (int c = 0; c < 3; c++) rgb[c] = m->diffuse[c] * p->diffuse[i][c] + m->specular * S[c];
}

double material_cost_unprojected(const ar_material_problem *p, const double y[AR_MATERIAL_PARAMS]) {
  double sum = 0, S[3], dS[3];
  for (int i = 0; i < p->n; i++) {
    material_specular(p, i, y[4], S, dS);
    for (int c = 0; c < 3; c++) sum += fabs(y[c] * p->diffuse[i][c] + y[3] * S[c] - p->samples[i].radiance[c]);
  }
  return sum / (3.0 * p->n * p->scale);
}

double ar_material_cost(const ar_material_problem *p, const double x[AR_MATERIAL_PARAMS]) {
  double y[AR_MATERIAL_PARAMS];
  memcpy(y, x, sizeof y);
  material_project(y);
  ((ar_material_problem *)p)->evaluations++;
  return material_cost_unprojected(p, y);
}

long ar_material_evaluations(ar_material_problem *p, bool reset) {
  long n = p->evaluations;
  if (reset) p->evaluations = 0;
  return n;
}

/* >>Levenberg-Marquardt ------------------------------------------------------------------------- */

/* J^T J, J^T r and the sum of squares of the relative residuals at y. */
double material_normal_equations(const ar_material_problem *p, const double y[AR_MATERIAL_PARAMS],
                                 double H[AR_MATERIAL_PARAMS][AR_MATERIAL_PARAMS], double g[AR_MATERIAL_PARAMS]) {
  memset(H, 0, sizeof(double) * AR_MATERIAL_PARAMS * AR_MATERIAL_PARAMS);
  memset(g, 0, sizeof(double) * AR_MATERIAL_PARAMS);
  double ss = 0, S[3], dS[3];
  for (int i = 0; i < p->n; i++) {
    material_specular(p, i, y[4], S, dS);
    for (int c = 0; c < 3; c++) {
      double J[AR_MATERIAL_PARAMS] = {0};
      J[c] = p->diffuse[i][c] / p->scale, J[3] = S[c] / p->scale, J[4] = y[3] * dS[c] / p->scale;
      double r = (y[c] * p->diffuse[i][c] + y[3] * S[c] - p->samples[i].radiance[c]) / p->scale;
      ss += r * r;
      for (int a = 0; a < AR_MATERIAL_PARAMS; a++) {
        g[a] += J[a] * r;
        for (int b = 0; b < AR_MATERIAL_PARAMS; b++) H[a][b] += J[a] * J[b];
      }
    }
  }
  return ss;
}

/* Solves A x = b (n x n, Gaussian elimination with partial pivoting); false when singular. */
bool material_solve(int n, double A[AR_MATERIAL_PARAMS][AR_MATERIAL_PARAMS], double b[AR_MATERIAL_PARAMS]) {
  for (int k = 0; k < n; k++) {
    int piv = k;
    for (int i = k + 1; i < n; i++)
      if (fabs(A[i][k]) > fabs(A[piv][k])) piv = i;
    if (!(fabs(A[piv][k]) > 1e-300)) return false;
    for (int j = 0; j < n; j++) {
      double t = A[k][j];
      A[k][j] = A[piv][j], A[piv][j] = t;
    }
    double t = b[k];
    b[k] = b[piv], b[piv] = t;
    for (int i = k + 1; i < n; i++) {
      double f = A[i][k] / A[k][k];
      for (int j = k; j < n; j++) A[i][j] -= f * A[k][j];
      b[i] -= f * b[k];
    }
  }
  for (int k = n - 1; k >= 0; k--) {
    for (int j = k + 1; j < n; j++) b[k] -= A[k][j] * b[j];
    b[k] /= A[k][k];
  }
  return true;
}

static double sum_of_squares(const ar_material_problem *p, const double y[AR_MATERIAL_PARAMS]) {
  double ss = 0, S[3], dS[3];
  for (int i = 0; i < p->n; i++) {
    material_specular(p, i, y[4], S, dS);
    for (int c = 0; c < 3; c++) {
      double r = (y[c] * p->diffuse[i][c] + y[3] * S[c] - p->samples[i].radiance[c]) / p->scale;
      ss += r * r;
    }
  }
  return ss;
}

double ar_material_refine_lm(const ar_material_problem *p, double x[AR_MATERIAL_PARAMS], int iterations) {
  ar_material_problem *q = (ar_material_problem *)p;
  material_project(x);
  double lambda = 1e-3, H[AR_MATERIAL_PARAMS][AR_MATERIAL_PARAMS], g[AR_MATERIAL_PARAMS];
  double ss = material_normal_equations(p, x, H, g);
  q->evaluations += 2; /* the residuals and the Jacobian */
  for (int it = 0; it < iterations && ss > 0; it++) {
    double A[AR_MATERIAL_PARAMS][AR_MATERIAL_PARAMS], step[AR_MATERIAL_PARAMS], y[AR_MATERIAL_PARAMS];
    memcpy(A, H, sizeof A);
    for (int a = 0; a < AR_MATERIAL_PARAMS; a++) A[a][a] += lambda * (H[a][a] + 1e-12), step[a] = -g[a];
    if (!material_solve(AR_MATERIAL_PARAMS, A, step)) {
      lambda *= 10;
      continue;
    }
    for (int a = 0; a < AR_MATERIAL_PARAMS; a++) y[a] = x[a] + step[a];
    material_project(y);
    double ss_new = sum_of_squares(p, y);
    q->evaluations++;
    if (ss_new < ss) {
      double gain = (ss - ss_new) / ss;
      memcpy(x, y, sizeof y);
      ss = material_normal_equations(p, x, H, g);
      q->evaluations++;
      lambda = fmax(lambda / 10, 1e-12);
      if (gain < 1e-12) break;
    } else if ((lambda *= 10) > 1e12)
      break;
  }
  return ar_material_cost(p, x);
}
