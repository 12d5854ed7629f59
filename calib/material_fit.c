/* Fitting the table's Phong model: the diffuse albedo by linear least squares with a virtual light
 * (Gibson et al. 2001), then the full model by the paper's steady-state genetic algorithm with what
 * it lacked (n on a log scale, tournaments, elitism, adaptive mutation, LM on the best genomes,
 * restarts), and the 95 % intervals that say whether rho_s and n are determined at all. */
#include "material_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* >>the linear diffuse step -------------------------------------------------------------------- */

/* Least squares of L = rho D + b over the samples kept (b fixed at 0 when fit_b is false). */
static void line_fit(const double *D, const double *L, const bool *keep, int n, bool fit_b, double *rho, double *b) {
  double sd = 0, sl = 0, sdd = 0, sdl = 0;
  int m = 0;
  for (int i = 0; i < n; i++)
    if (keep[i]) sd += D[i], sl += L[i], sdd += D[i] * D[i], sdl += D[i] * L[i], m++;
  *b = 0;
  double det = m * sdd - sd * sd;
  if (fit_b && m > 2 && det > 1e-12 * m * sdd) {
    *rho = (m * sdl - sd * sl) / det;
    *b = (sl - *rho * sd) / m;
  }
  if (!fit_b || *b < 0 || m <= 2 || !(det > 1e-12 * m * sdd)) *rho = sdd > 0 ? sdl / sdd : 0, *b = 0;
  *rho = fmin(fmax(*rho, 0), 1);
}

int ar_material_fit_diffuse(const ar_material_problem *p, double rho_d[3], double virtual_light[3]) {
  if (p->n <= 0) return AR_EINVAL;
  double *D = malloc(sizeof(double) * (size_t)p->n), *L = malloc(sizeof(double) * (size_t)p->n);
  double *res = malloc(sizeof(double) * (size_t)p->n);
  bool *keep = malloc((size_t)p->n);
  if (!D || !L || !res || !keep) {
    free(D), free(L), free(res), free(keep);
    return AR_ENOMEM;
  }
  for (int c = 0; c < 3; c++) {
    double mean = 0, var = 0, b = 0;
    for (int i = 0; i < p->n; i++) D[i] = p->diffuse[i][c], L[i] = p->samples[i].radiance[c], keep[i] = true, mean += D[i];
    mean /= p->n;
    for (int i = 0; i < p->n; i++) var += (D[i] - mean) * (D[i] - mean) / p->n;
    /* The virtual light is told from the albedo only where the irradiance varies over the samples. */
    bool fit_b = sqrt(var) > 0.1 * mean;
    for (int iteration = 0; iteration < 4; iteration++) {
      line_fit(D, L, keep, p->n, fit_b, &rho_d[c], &b);
      /* Samples far above the line are highlights, not diffuse: left out of the next solve. */
      double sum = 0;
      int m = 0;
      for (int i = 0; i < p->n; i++) res[i] = L[i] - (rho_d[c] * D[i] + b), sum += keep[i] ? fabs(res[i]) : 0, m += keep[i];
      double mad = m ? sum / m : 0;
      for (int i = 0; i < p->n; i++) keep[i] = res[i] < 3 * mad + 1e-12 * fabs(L[i]);
    }
    virtual_light[c] = b > 0 ? b / fmax(rho_d[c] * mean + b, 1e-300) : 0;
  }
  free(D), free(L), free(res), free(keep);
  return AR_OK;
}

/* >>the genetic algorithm ---------------------------------------------------------------------- */

typedef struct genome {
  double x[AR_MATERIAL_PARAMS];
  double cost;
  bool refined;
} genome;

typedef struct ga {
  ar_material_problem *p;
  const ar_material_fit_options *o;
  ar_rng rng;
  genome *pop;
  int size;
  double lo[AR_MATERIAL_PARAMS], hi[AR_MATERIAL_PARAMS];
  double sigma;        /* mutation step, a fraction of each parameter's range */
  int successes, trials;
} ga;

/* The paper's n is a plain number between the bounds; ours is ln n. */
static void to_gene_space(const ga *g, double x[AR_MATERIAL_PARAMS]) {
  if (g->o->paper) x[4] = exp(x[4]);
}
static void from_gene_space(const ga *g, const double gene[AR_MATERIAL_PARAMS], double x[AR_MATERIAL_PARAMS]) {
  memcpy(x, gene, sizeof(double) * AR_MATERIAL_PARAMS);
  if (g->o->paper) x[4] = log(fmax(x[4], AR_MATERIAL_N_MIN));
}

static void evaluate(ga *g, genome *e) {
  double x[AR_MATERIAL_PARAMS];
  from_gene_space(g, e->x, x);
  e->cost = ar_material_cost(g->p, x);
  e->refined = false;
}

static void random_genome(ga *g, genome *e, const double *diffuse_seed) {
  for (int k = 0; k < AR_MATERIAL_PARAMS; k++) e->x[k] = g->lo[k] + (g->hi[k] - g->lo[k]) * ar_rng_uniform(&g->rng);
  e->x[3] *= e->x[3]; /* rho_s: small values as likely as large ones are not */
  if (diffuse_seed && ar_rng_uniform(&g->rng) < 0.5)
    for (int c = 0; c < 3; c++) e->x[c] = fmin(1, diffuse_seed[c] * (0.7 + 0.6 * ar_rng_uniform(&g->rng)));
  evaluate(g, e);
}

static int by_cost(const void *a, const void *b) {
  double x = ((const genome *)a)->cost, y = ((const genome *)b)->cost;
  return (x > y) - (x < y);
}

/* Tournament: the best of k drawn at random. The paper's: roulette on the fitness q = 1 / cost
 * (a zero cost, a perfect genome, is picked outright). */
static const genome *select_parent(ga *g) {
  if (g->o->paper) {
    double total = 0;
    for (int i = 0; i < g->size; i++) {
      if (g->pop[i].cost <= 0) return &g->pop[i];
      total += 1 / g->pop[i].cost;
    }
    double r = ar_rng_uniform(&g->rng) * total;
    for (int i = 0; i < g->size; i++)
      if ((r -= 1 / g->pop[i].cost) <= 0) return &g->pop[i];
    return &g->pop[g->size - 1];
  }
  int k = g->o->tournament > 0 ? g->o->tournament : 3;
  const genome *best = NULL;
  for (int i = 0; i < k; i++) {
    const genome *c = &g->pop[(int)(ar_rng_uniform(&g->rng) * g->size)];
    if (!best || c->cost < best->cost) best = c;
  }
  return best;
}

/* Blend crossover (BLX-0.25) and Gaussian mutation of each gene with probability 1/2. */
static void make_child(ga *g, const genome *a, const genome *b, genome *child) {
  for (int k = 0; k < AR_MATERIAL_PARAMS; k++) {
    double t = -0.25 + 1.5 * ar_rng_uniform(&g->rng);
    double v = a->x[k] + t * (b->x[k] - a->x[k]);
    if (ar_rng_uniform(&g->rng) < 0.5) v += g->sigma * (g->hi[k] - g->lo[k]) * ar_rng_normal(&g->rng);
    child->x[k] = fmin(fmax(v, g->lo[k]), g->hi[k]);
  }
  evaluate(g, child);
}

static int worst_index(const ga *g) {
  int w = 0;
  for (int i = 1; i < g->size; i++)
    if (g->pop[i].cost > g->pop[w].cost) w = i;
  return w;
}

static int best_index(const ga *g) {
  int b = 0;
  for (int i = 1; i < g->size; i++)
    if (g->pop[i].cost < g->pop[b].cost) b = i;
  return b;
}

/* The 1/5 success rule over windows of 40 children. */
static void adapt_mutation(ga *g, bool success) {
  if (g->o->paper) return;
  g->successes += success, g->trials++;
  if (g->trials < 40) return;
  g->sigma *= (double)g->successes / g->trials > 0.2 ? 1.25 : 0.8;
  g->sigma = fmin(fmax(g->sigma, 1e-5), 0.3);
  g->successes = g->trials = 0;
}

/* LM from the best genome not yet refined. */
static void refine_best(ga *g, int *refinements) {
  genome *b = &g->pop[best_index(g)];
  if (b->refined || g->o->no_refine || g->o->paper) return;
  double x[AR_MATERIAL_PARAMS];
  from_gene_space(g, b->x, x);
  double cost = ar_material_refine_lm(g->p, x, 15);
  if (cost < b->cost) {
    memcpy(b->x, x, sizeof x);
    to_gene_space(g, b->x);
    b->cost = cost;
  }
  b->refined = true;
  (*refinements)++;
}

static void restart(ga *g, const double *diffuse_seed) {
  qsort(g->pop, (size_t)g->size, sizeof *g->pop, by_cost);
  int keep = g->o->elite > 0 ? g->o->elite : 5;
  for (int i = keep; i < g->size; i++) random_genome(g, &g->pop[i], diffuse_seed);
  g->sigma = 0.1;
}

static void run_ga(ga *g, const double *diffuse_seed, ar_material_estimate *out) {
  const ar_material_fit_options *o = g->o;
  long budget = o->max_evaluations > 0 ? o->max_evaluations : 20000;
  int stall_limit = o->stall > 0 ? o->stall : 600, stall = 0;
  double best = INFINITY;
  for (int i = 0; i < g->size; i++) random_genome(g, &g->pop[i], diffuse_seed);
  /* the linear step's albedo, no specular, a middling n: the diffuse answer is in from the start */
  for (int c = 0; c < 3; c++) g->pop[0].x[c] = diffuse_seed[c];
  g->pop[0].x[3] = 0, g->pop[0].x[4] = o->paper ? 10 : log(10);
  evaluate(g, &g->pop[0]);
  while (g->p->evaluations < budget) {
    genome child;
    make_child(g, select_parent(g), select_parent(g), &child);
    out->steps++;
    int w = worst_index(g);
    bool enters = child.cost < g->pop[w].cost;
    if (enters) g->pop[w] = child;
    adapt_mutation(g, enters);
    double now = g->pop[best_index(g)].cost;
    if (now < best * (1 - 1e-9)) best = now, stall = 0;
    else stall++;
    if (best <= 1e-12) break; /* a perfect genome: its fitness 1 / cost is unbounded */
    if (out->steps % 200 == 0 || stall == stall_limit / 2) refine_best(g, &out->refinements);
    if (stall >= stall_limit && !o->paper) {
      if (out->restarts >= (o->restarts > 0 ? o->restarts : 1)) break; /* restarted and nothing better: done */
      restart(g, diffuse_seed);
      out->restarts++;
      stall = 0;
    }
  }
  refine_best(g, &out->refinements);
}

/* >>intervals and identifiability ---------------------------------------------------------------- */

/* The diffuse-only model: rho_d = sum D L / sum D^2 per channel, rho_s = 0. */
static void diffuse_only(const ar_material_problem *p, ar_material *m) {
  for (int c = 0; c < 3; c++) {
    double sdl = 0, sdd = 0;
    for (int i = 0; i < p->n; i++) sdl += p->diffuse[i][c] * p->samples[i].radiance[c], sdd += p->diffuse[i][c] * p->diffuse[i][c];
    m->diffuse[c] = sdd > 0 ? fmin(fmax(sdl / sdd, 0), 1) : 0;
  }
  m->specular = 0, m->exponent = 1;
}

/* Relative RMS of the residuals of material m. */
static double rms_of(const ar_material_problem *p, const ar_material *m) {
  double ss = 0;
  for (int i = 0; i < p->n; i++) {
    double v[3];
    ar_material_predict(p, i, m, v);
    for (int c = 0; c < 3; c++) ss += (v[c] - p->samples[i].radiance[c]) * (v[c] - p->samples[i].radiance[c]);
  }
  return sqrt(ss / (3.0 * p->n)) / p->scale;
}

/* 95 % intervals from (J^T J)^-1 scaled by the residuals' variance, with a floor of 0.5 % of the
 * radiance (the model's and the camera's error never vanish: noise-free data must not make an
 * undetermined parameter look determined). */
static void intervals(const ar_material_problem *p, const double x[AR_MATERIAL_PARAMS], ar_material_estimate *e) {
  double H[AR_MATERIAL_PARAMS][AR_MATERIAL_PARAMS], g[AR_MATERIAL_PARAMS], sd[AR_MATERIAL_PARAMS];
  double ss = material_normal_equations(p, x, H, g);
  int m = 3 * p->n, dof = m > AR_MATERIAL_PARAMS ? m - AR_MATERIAL_PARAMS : 1;
  double var = fmax(ss / dof, 0.005 * 0.005);
  e->rms_relative = sqrt(ss / m);
  for (int k = 0; k < AR_MATERIAL_PARAMS; k++) {
    double A[AR_MATERIAL_PARAMS][AR_MATERIAL_PARAMS], col[AR_MATERIAL_PARAMS] = {0};
    memcpy(A, H, sizeof A);
    for (int a = 0; a < AR_MATERIAL_PARAMS; a++) A[a][a] += 1e-12 * (H[a][a] + 1e-30);
    col[k] = 1;
    sd[k] = material_solve(AR_MATERIAL_PARAMS, A, col) && col[k] > 0 ? sqrt(var * col[k]) : INFINITY;
  }
  for (int c = 0; c < 3; c++) e->ci_diffuse[c][0] = fmax(0, x[c] - 1.96 * sd[c]), e->ci_diffuse[c][1] = fmin(1, x[c] + 1.96 * sd[c]);
  e->ci_specular[0] = fmax(0, x[3] - 1.96 * sd[3]), e->ci_specular[1] = fmin(1, x[3] + 1.96 * sd[3]);
  double lo[AR_MATERIAL_PARAMS], hi[AR_MATERIAL_PARAMS];
  ar_material_param_bounds(lo, hi);
  e->ci_exponent[0] = exp(fmax(lo[4], x[4] - 1.96 * sd[4]));
  e->ci_exponent[1] = exp(fmin(hi[4], x[4] + 1.96 * sd[4]));
  double rel_s = 1.96 * sd[3] / fmax(x[3], 1e-12), span_n = 1.96 * sd[4];
  /* The intervals take the residuals for independent noise; a model error shared by many samples
   * (the light's, the camera's) makes them too narrow. So the highlight must also show: the lobe
   * must explain much of what the diffuse-only model leaves (under an even light it explains
   * nearly nothing: rho_s adds to rho_d and n trades with both). */
  ar_material d;
  diffuse_only(p, &d);
  e->rms_diffuse_only = rms_of(p, &d);
  double gain = e->rms_diffuse_only / fmax(e->rms_relative, 1e-12);
  e->specular_identifiable = x[3] > 1e-4 && rel_s <= 0.25 && span_n <= log(1.5) && gain >= MATERIAL_HIGHLIGHT_GAIN;
  if (e->specular_identifiable)
    snprintf(e->reason, sizeof e->reason,
             "the samples hold a highlight: the lobe takes the residual from %.1f %% to %.1f %%; rho_s within +-%.1f %%, "
             "n within x/%.3f (95 %%)", 100 * e->rms_diffuse_only, 100 * e->rms_relative, 100 * rel_s, exp(span_n));
  else if (x[3] <= 1e-4)
    snprintf(e->reason, sizeof e->reason, "no specular reflection found (rho_s = %.2g): n is not determined", x[3]);
  else if (gain < MATERIAL_HIGHLIGHT_GAIN)
    snprintf(e->reason, sizeof e->reason,
             "rho_s and n are not determined: no highlight in the samples (the lobe takes the residual only from %.2f %% to "
             "%.2f %%; rho_s +-%.0f %%, n x/%.2f as if the residuals were independent)",
             100 * e->rms_diffuse_only, 100 * e->rms_relative, 100 * fmin(rel_s, 9.99), exp(fmin(span_n, 20)));
  else
    snprintf(e->reason, sizeof e->reason,
             "rho_s and n are not determined: their 95 %% intervals are rho_s +-%.0f %% and n x/%.2f (no highlight in the samples)",
             100 * fmin(rel_s, 9.99), exp(fmin(span_n, 20)));
}

int ar_material_fit(ar_material_problem *p, const ar_material_fit_options *opt, ar_material_estimate *out) {
  memset(out, 0, sizeof *out);
  if (!p || p->n <= 0) {
    ar_log(AR_LOG_ERROR, "material: no samples to fit");
    return AR_EINVAL;
  }
  int64_t t0 = ar_now_ns();
  ar_material_fit_options defaults = {0};
  const ar_material_fit_options *o = opt ? opt : &defaults;
  int rc = ar_material_fit_diffuse(p, out->diffuse_linear, out->virtual_light);
  ga g = {.p = p, .o = o, .size = o->population > 0 ? o->population : 100, .sigma = 0.1};
  g.pop = rc ? NULL : calloc((size_t)g.size, sizeof *g.pop);
  if (rc || !g.pop) return rc ? rc : AR_ENOMEM;
  ar_rng_seed(&g.rng, o->seed);
  ar_material_param_bounds(g.lo, g.hi);
  if (o->paper) g.lo[4] = AR_MATERIAL_N_MIN, g.hi[4] = AR_MATERIAL_N_MAX;
  long before = ar_material_evaluations(p, true);
  run_ga(&g, out->diffuse_linear, out);
  double x[AR_MATERIAL_PARAMS];
  from_gene_space(&g, g.pop[best_index(&g)].x, x);
  free(g.pop);
  material_project(x);
  out->cost = ar_material_cost(p, x);
  ar_material_from_params(x, &out->fit);
  intervals(p, x, out);
  out->material = out->fit;
  if (!out->specular_identifiable) diffuse_only(p, &out->material);
  out->evaluations = ar_material_evaluations(p, false);
  p->evaluations += before;
  out->ms = (double)(ar_now_ns() - t0) * 1e-6;
  return AR_OK;
}

/* >>lightings that do not describe their frames ------------------------------------------------- */

static int compare_doubles(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

int ar_material_check_lightings(const ar_material_problem *p, const ar_material *m, int n_lightings, double tolerance,
                                bool *keep) {
  double *ratio = malloc(sizeof(double) * (size_t)p->n);
  int dropped = 0;
  if (!ratio) return AR_ENOMEM;
  for (int k = 0; k < n_lightings; k++) {
    int n = 0;
    for (int i = 0; i < p->n; i++) {
      if (p->samples[i].lighting != k) continue;
      double v[3];
      ar_material_predict(p, i, m, v);
      double model = 0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2];
      const double *r = p->samples[i].radiance;
      if (model > 0) ratio[n++] = (0.2126 * r[0] + 0.7152 * r[1] + 0.0722 * r[2]) / model;
    }
    qsort(ratio, (size_t)n, sizeof *ratio, compare_doubles);
    keep[k] = n == 0 || fabs(ratio[n / 2] - 1) <= tolerance;
    dropped += !keep[k];
  }
  free(ratio);
  return dropped;
}
