/* arlux bench material: the paper's experiment (random Phong materials, 1000 samples, 100 genomes)
 * with the paper's GA and ours; population, sample count and budget against parameter error and
 * time; ours against NLopt's global optimisers (CRS2-LM, ISRES, DIRECT-L, MLSL with BOBYQA) and a
 * multistart Levenberg-Marquardt on the same cost with the same budget. */
#include "arbench.h"
#include "bench_common.h"

#include "arcalib.h"

#include <math.h>
#include <nlopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef enum method { OURS, OURS_GA_ONLY, PAPER_GA, NLOPT_CRS2, NLOPT_ISRES, NLOPT_DIRECT, NLOPT_MLSL, MULTISTART_LM } method;
static const char *const method_names[] = {"ours", "ours-ga-only", "paper-ga", "nlopt-crs2-lm", "nlopt-isres",
                                           "nlopt-direct-l", "nlopt-mlsl-bobyqa", "multistart-lm"};

typedef struct setting {
  method how;
  int materials, samples, population, budget;
  double noise;
} setting;

typedef struct errors {
  double diffuse, specular, exponent;       /* medians of the relative errors */
  double diffuse90, specular90, exponent90; /* 90th percentiles */
  double ms, evaluations;                   /* medians per fit */
} errors;

static int compare(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double quantile(double *v, int n, double q) {
  qsort(v, (size_t)n, sizeof *v, compare);
  return v[(int)fmin(n - 1, floor(q * n))];
}

static double nlopt_cost(unsigned n, const double *x, double *grad, void *data) {
  (void)n, (void)grad;
  return ar_material_cost(data, x);
}

/* An NLopt algorithm from the middle of the box, bounded, with the budget. */
static void run_nlopt(ar_material_problem *p, method how, int budget, double x[AR_MATERIAL_PARAMS]) {
  nlopt_algorithm a = how == NLOPT_CRS2 ? NLOPT_GN_CRS2_LM
                      : how == NLOPT_ISRES ? NLOPT_GN_ISRES
                      : how == NLOPT_DIRECT ? NLOPT_GN_DIRECT_L : NLOPT_G_MLSL_LDS;
  nlopt_opt o = nlopt_create(a, AR_MATERIAL_PARAMS);
  double lo[AR_MATERIAL_PARAMS], hi[AR_MATERIAL_PARAMS], f;
  ar_material_param_bounds(lo, hi);
  nlopt_set_lower_bounds(o, lo);
  nlopt_set_upper_bounds(o, hi);
  nlopt_set_min_objective(o, nlopt_cost, p);
  nlopt_set_maxeval(o, budget);
  nlopt_srand(7); /* NLopt's stochastic algorithms, seeded: the same rows every run */
  nlopt_opt local = NULL;
  if (how == NLOPT_MLSL) {
    local = nlopt_create(NLOPT_LN_BOBYQA, AR_MATERIAL_PARAMS);
    nlopt_set_xtol_rel(local, 1e-7);
    nlopt_set_maxeval(local, budget / 10);
    nlopt_set_local_optimizer(o, local);
  }
  for (int k = 0; k < AR_MATERIAL_PARAMS; k++) x[k] = (lo[k] + hi[k]) / 2;
  x[3] = 0.1;
  nlopt_optimize(o, x, &f);
  nlopt_destroy(o);
  if (local) nlopt_destroy(local);
}

/* LM from a grid of starts (rho_d from the linear step; rho_s 0.02, 0.1, 0.3; n 2, 10, 50, 200),
 * the budget shared among them; the best kept. */
static void run_multistart(ar_material_problem *p, int budget, double best[AR_MATERIAL_PARAMS]) {
  double rho[3], b[3], best_cost = INFINITY;
  ar_material_fit_diffuse(p, rho, b);
  static const double rs[] = {0.02, 0.1, 0.3}, ns[] = {2, 10, 50, 200};
  int iterations = budget / 12 / 3;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 4; j++) {
      double x[AR_MATERIAL_PARAMS] = {rho[0], rho[1], rho[2], rs[i], log(ns[j])};
      double c = ar_material_refine_lm(p, x, iterations > 1 ? iterations : 1);
      if (c < best_cost) best_cost = c, memcpy(best, x, sizeof x);
    }
}

static void fit_one(ar_material_problem *p, const setting *s, int k, ar_material *out) {
  double x[AR_MATERIAL_PARAMS];
  if (s->how <= PAPER_GA) {
    ar_material_fit_options o = {.seed = (uint64_t)k, .population = s->population, .max_evaluations = s->budget,
                                 .no_refine = s->how == OURS_GA_ONLY, .paper = s->how == PAPER_GA};
    ar_material_estimate e;
    ar_material_fit(p, &o, &e);
    *out = e.fit;
    return;
  }
  if (s->how == MULTISTART_LM) run_multistart(p, s->budget, x);
  else run_nlopt(p, s->how, s->budget, x);
  ar_material_from_params(x, out);
}

static int measure(const setting *s, errors *out) {
  int n = s->materials;
  double *v[5];
  for (int i = 0; i < 5; i++) v[i] = calloc((size_t)n, sizeof(double));
  int rc = AR_OK;
  for (int k = 0; k < n && !rc; k++) {
    ar_material truth, fit;
    ar_render_lighting l;
    ar_material_sample *samples;
    ar_material_problem *p = NULL;
    rc = ar_material_experiment(500 + (uint64_t)k, s->samples, s->noise, true, &truth, &l, &samples);
    if (!rc) rc = ar_material_problem_create(&p, samples, s->samples, &l, 1);
    if (!rc) {
      ar_material_evaluations(p, true);
      int64_t t0 = ar_now_ns();
      fit_one(p, s, k, &fit);
      v[3][k] = (double)(ar_now_ns() - t0) * 1e-6;
      v[4][k] = (double)ar_material_evaluations(p, false);
      double d = 0;
      for (int c = 0; c < 3; c++) d = fmax(d, fabs(fit.diffuse[c] - truth.diffuse[c]) / truth.diffuse[c]);
      v[0][k] = d, v[1][k] = fabs(fit.specular - truth.specular) / truth.specular;
      v[2][k] = fabs(fit.exponent - truth.exponent) / truth.exponent;
    }
    ar_material_problem_destroy(p);
    free(samples);
  }
  if (!rc) {
    double *w = malloc(sizeof(double) * (size_t)n);
    double *dst[3][2] = {{&out->diffuse, &out->diffuse90}, {&out->specular, &out->specular90}, {&out->exponent, &out->exponent90}};
    for (int i = 0; i < 3; i++) {
      memcpy(w, v[i], sizeof(double) * (size_t)n);
      *dst[i][0] = quantile(w, n, 0.5);
      memcpy(w, v[i], sizeof(double) * (size_t)n);
      *dst[i][1] = quantile(w, n, 0.9);
    }
    out->ms = quantile(v[3], n, 0.5), out->evaluations = quantile(v[4], n, 0.5);
    free(w);
  }
  for (int i = 0; i < 5; i++) free(v[i]);
  return rc;
}

static void row(bench_out *b, const char *table, const setting *s) {
  errors e;
  if (measure(s, &e)) return;
  cJSON *r = cJSON_CreateObject();
  cJSON_AddStringToObject(r, "table", table);
  cJSON_AddStringToObject(r, "method", method_names[s->how]);
  cJSON_AddNumberToObject(r, "materials", s->materials);
  cJSON_AddNumberToObject(r, "samples", s->samples);
  cJSON_AddNumberToObject(r, "population", s->population);
  cJSON_AddNumberToObject(r, "budget", s->budget);
  cJSON_AddNumberToObject(r, "noise", s->noise);
  cJSON_AddNumberToObject(r, "error_diffuse", e.diffuse);
  cJSON_AddNumberToObject(r, "error_specular", e.specular);
  cJSON_AddNumberToObject(r, "error_exponent", e.exponent);
  cJSON_AddNumberToObject(r, "error_diffuse_p90", e.diffuse90);
  cJSON_AddNumberToObject(r, "error_specular_p90", e.specular90);
  cJSON_AddNumberToObject(r, "error_exponent_p90", e.exponent90);
  cJSON_AddNumberToObject(r, "error", fmax(e.diffuse, fmax(e.specular, e.exponent)));
  cJSON_AddNumberToObject(r, "ms", e.ms);
  cJSON_AddNumberToObject(r, "evaluations", e.evaluations);
  char text[320];
  snprintf(text, sizeof text,
           "%-11s %-18s samples %4d pop %3d budget %5d noise %.1f %%: median error rho_d %7.3f %% rho_s %7.3f %% "
           "n %8.3f %% (p90 %.2f / %.2f / %.2f %%), %6.1f ms, %6.0f evaluations",
           table, method_names[s->how], s->samples, s->population, s->budget, 100 * s->noise, 100 * e.diffuse,
           100 * e.specular, 100 * e.exponent, 100 * e.diffuse90, 100 * e.specular90, 100 * e.exponent90, e.ms,
           e.evaluations);
  bench_row(b, r, text);
}

int ar_bench_material(bool quick, bool json) {
  bench_out b;
  bench_begin(&b, "material", json);
  int materials = quick ? 3 : 50, budget = quick ? 5000 : 20000;
  /* the paper's setting, reproduced (its GA) and beaten (ours), noise-free and with 1 % and 3 % noise */
  static const double noises[] = {0, 0.01, 0.03};
  for (int i = 0; i < (quick ? 2 : 3); i++)
    for (method m = OURS; m <= PAPER_GA; m++)
      row(&b, "paper", &(setting){m, materials, 1000, 100, budget, noises[i]});
  /* the peers on the same cost, the same budget, 1 % noise */
  for (method m = NLOPT_CRS2; m <= MULTISTART_LM; m++)
    row(&b, "peers", &(setting){m, materials, 1000, 100, budget, 0.01});
  row(&b, "peers", &(setting){OURS, materials, 1000, 100, budget, 0.01});
  if (quick) return bench_end(&b);
  static const int populations[] = {20, 50, 100, 200}, sample_counts[] = {100, 300, 1000, 3000};
  static const int budgets[] = {1000, 3000, 10000, 20000};
  for (int i = 0; i < 4; i++) row(&b, "population", &(setting){OURS, materials, 1000, populations[i], budget, 0.01});
  for (int i = 0; i < 4; i++) row(&b, "samples", &(setting){OURS, materials, sample_counts[i], 100, budget, 0.01});
  for (int i = 0; i < 4; i++) row(&b, "budget", &(setting){OURS, materials, 1000, 100, budgets[i], 0.01});
  row(&b, "budget", &(setting){PAPER_GA, materials, 1000, 100, 5 * budget, 0.01}); /* five times the budget */
  return bench_end(&b);
}
