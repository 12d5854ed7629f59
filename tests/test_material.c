/* The table's material (issue: material reconstruction): the tabulated model against the exact
 * integral, the paper's experiment (50 random Phong materials, 1000 samples, 100 genomes) with the
 * issue's targets noise-free and against the noise level, identifiability, determinism and the
 * degenerate inputs. */
#include "arcalib.h"
#include "test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int compare(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double median(double *v, int n) {
  qsort(v, (size_t)n, sizeof *v, compare);
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

static ar_material_problem *problem_of(const ar_material_sample *s, int n, const ar_render_lighting *l) {
  ar_material_problem *p;
  assert_int_equal(ar_material_problem_create(&p, s, n, l, 1), AR_OK);
  return p;
}

static void fit(const ar_material_sample *s, int n, const ar_render_lighting *l, uint64_t seed, ar_material_estimate *e) {
  ar_material_problem *p = problem_of(s, n, l);
  ar_material_fit_options o = {.seed = seed};
  assert_int_equal(ar_material_fit(p, &o, e), AR_OK);
  ar_material_problem_destroy(p);
}

static double diffuse_error(const ar_material *fit, const ar_material *truth) {
  double e = 0;
  for (int c = 0; c < 3; c++) e = fmax(e, fabs(fit->diffuse[c] - truth->diffuse[c]) / truth->diffuse[c]);
  return e;
}

/* Median relative errors of rho_d (worst channel), rho_s and n over count random materials. */
static void experiment(int count, double noise, double err[3], double *ms) {
  double *ed = malloc(sizeof(double) * count), *es = malloc(sizeof(double) * count), *en = malloc(sizeof(double) * count);
  *ms = 0;
  for (int k = 0; k < count; k++) {
    ar_material truth;
    ar_render_lighting l;
    ar_material_sample *s;
    assert_int_equal(ar_material_experiment(500 + k, 1000, noise, true, &truth, &l, &s), AR_OK);
    ar_material_estimate e;
    fit(s, 1000, &l, k, &e);
    ed[k] = diffuse_error(&e.fit, &truth);
    es[k] = fabs(e.fit.specular - truth.specular) / truth.specular;
    en[k] = fabs(e.fit.exponent - truth.exponent) / truth.exponent;
    *ms += e.ms / count;
    free(s);
  }
  err[0] = median(ed, count), err[1] = median(es, count), err[2] = median(en, count);
  free(ed), free(es), free(en);
}

/* >>the model ---------------------------------------------------------------------------------- */

static void tables_match_the_exact_integral(void **state) {
  (void)state;
  ar_material m = {.diffuse = {0.3, 0.2, 0.1}, .specular = 0.2};
  ar_render_lighting l;
  ar_material_sample *s;
  assert_int_equal(ar_material_experiment(7, 200, 0, false, &m, &l, &s), AR_OK);
  ar_material_problem *p = problem_of(s, 200, &l);
  static const double exponents[] = {0.5, 1, 7, 30, 200, 1000};
  for (size_t k = 0; k < sizeof exponents / sizeof *exponents; k++) {
    m.exponent = exponents[k];
    double worst = 0, scale = 0;
    for (int i = 0; i < 200; i++) {
      double exact[3], tab[3];
      ar_material_render_exact(&l, &s[i], &m, exact);
      ar_material_predict(p, i, &m, tab);
      for (int c = 0; c < 3; c++) worst = fmax(worst, fabs(tab[c] - exact[c])), scale = fmax(scale, exact[c]);
    }
    /* binning at 0.3 degrees and the cubic in ln n: well under a camera's noise */
    printf("n %g: worst %.3g of %.3g\n", m.exponent, worst, scale);
    assert_true(worst < 0.005 * scale);
  }
  ar_material_problem_destroy(p);
  free(s);
}

/* >>the paper's experiment --------------------------------------------------------------------- */

static void noise_free_materials_meet_the_targets(void **state) {
  (void)state;
  double err[3], ms;
  experiment(50, 0, err, &ms);
  printf("noise-free, 50 materials: median errors rho_d %.4f %%, rho_s %.4f %%, n %.4f %%; %.0f ms a fit\n",
         100 * err[0], 100 * err[1], 100 * err[2], ms);
  assert_true(err[0] < 0.01);
  assert_true(err[1] < 0.02);
  assert_true(err[2] < 0.05);
}

static void camera_noise_stays_below_its_level(void **state) {
  (void)state;
  double err[3], ms;
  experiment(20, 0.02, err, &ms);
  printf("2 %% noise, 20 materials: median errors rho_d %.3f %%, rho_s %.3f %%, n %.3f %%\n", 100 * err[0],
         100 * err[1], 100 * err[2]);
  /* 1000 samples average a 2 % noise down: every parameter well inside the noise of one sample */
  assert_true(err[0] < 0.02);
  assert_true(err[1] < 0.02);
  assert_true(err[2] < 0.02);
}

static void same_seed_same_result(void **state) {
  (void)state;
  ar_material truth;
  ar_render_lighting l;
  ar_material_sample *s;
  assert_int_equal(ar_material_experiment(3, 1000, 0.01, true, &truth, &l, &s), AR_OK);
  ar_material_estimate a, b;
  fit(s, 1000, &l, 42, &a);
  fit(s, 1000, &l, 42, &b);
  assert_memory_equal(&a.fit, &b.fit, sizeof a.fit);
  assert_int_equal(a.evaluations, b.evaluations);
  free(s);
}

/* >>identifiability ---------------------------------------------------------------------------- */

/* Only the samples whose mirror direction lies far from every light: no highlight in them. */
static int without_highlights(ar_material_sample *s, int n, const ar_render_lighting *l) {
  int kept = 0;
  for (int i = 0; i < n; i++) {
    double r[3] = {-s[i].view[0], -s[i].view[1], s[i].view[2]}, closest = -1;
    for (int k = 0; k < l->n_lights; k++)
      closest = fmax(closest, r[0] * l->lights[k].dir[0] + r[1] * l->lights[k].dir[1] + r[2] * l->lights[k].dir[2]);
    if (closest < cos(50 * M_PI / 180)) s[kept++] = s[i];
  }
  return kept;
}

static void no_highlight_is_declared_not_identifiable(void **state) {
  (void)state;
  ar_material truth = {.diffuse = {0.4, 0.3, 0.2}, .specular = 0.08, .exponent = 80};
  ar_render_lighting l;
  ar_material_sample *s;
  assert_int_equal(ar_material_experiment(11, 4000, 0.01, false, &truth, &l, &s), AR_OK);
  int n = without_highlights(s, 4000, &l);
  assert_true(n > 300);
  ar_material_estimate e;
  fit(s, n, &l, 1, &e);
  printf("no highlight (%d samples): %s; rho_s in [%.3f, %.3f], n in [%.3g, %.3g]\n", n, e.reason, e.ci_specular[0],
         e.ci_specular[1], e.ci_exponent[0], e.ci_exponent[1]);
  assert_false(e.specular_identifiable);
  assert_true(e.ci_exponent[1] / e.ci_exponent[0] > 2.25); /* an honest interval, not a confident number */
  assert_true(e.material.specular == 0);                    /* what is kept: the diffuse-only fit */
  /* where the lobe never reaches a light, rho_s adds a near-constant term to rho_d: the albedo
   * stays within the specular's share */
  assert_true(diffuse_error(&e.material, &truth) < 0.25);

  /* the same material, the highlights seen: determined */
  free(s);
  assert_int_equal(ar_material_experiment(11, 1000, 0.01, false, &truth, &l, &s), AR_OK);
  fit(s, 1000, &l, 1, &e);
  assert_true(e.specular_identifiable);
  assert_true(e.ci_specular[0] <= truth.specular && truth.specular <= e.ci_specular[1]);
  assert_true(e.ci_exponent[0] <= truth.exponent && truth.exponent <= e.ci_exponent[1]);
  free(s);
}

/* Under an even light, seen from above (50 degrees or more, as a camera over a table is), the lobe
 * adds a near-constant term that rho_d can take: rho_s and n are not determined. */
static void even_light_is_declared_not_identifiable(void **state) {
  (void)state;
  ar_material truth = {.diffuse = {0.4, 0.3, 0.2}, .specular = 0.08, .exponent = 30};
  ar_render_lighting l;
  ar_material_sample *s;
  assert_int_equal(ar_material_experiment(13, 1000, 0, false, &truth, &l, &s), AR_OK);
  memset(&l, 0, sizeof l);
  l.sh.order = 2;
  for (int c = 0; c < 3; c++) l.sh.c[0][c] = sqrt(4 * M_PI); /* radiance 1 everywhere */
  ar_rng rng;
  ar_rng_seed(&rng, 5);
  int n = 0;
  for (int i = 0; i < 1000; i++) {
    if (s[i].view[2] < sin(50 * M_PI / 180)) continue;
    s[n] = s[i];
    ar_material_render_exact(&l, &s[n], &truth, s[n].radiance);
    for (int c = 0; c < 3; c++) s[n].radiance[c] *= 1 + 0.01 * ar_rng_normal(&rng);
    n++;
  }
  assert_true(n > 200);
  ar_material_estimate e;
  fit(s, n, &l, 6, &e);
  printf("even light: %s\n", e.reason);
  assert_false(e.specular_identifiable);
  assert_true(e.material.specular == 0);
  free(s);
}

static void matte_table_has_no_specular(void **state) {
  (void)state;
  ar_material truth = {.diffuse = {0.5, 0.45, 0.3}, .specular = 0, .exponent = 1};
  ar_render_lighting l;
  ar_material_sample *s;
  assert_int_equal(ar_material_experiment(5, 1000, 0.01, false, &truth, &l, &s), AR_OK);
  ar_material_estimate e;
  fit(s, 1000, &l, 2, &e);
  assert_false(e.specular_identifiable);
  assert_true(e.fit.specular < 0.01);
  assert_true(diffuse_error(&e.material, &truth) < 0.01);
  free(s);
}

/* >>degenerate inputs -------------------------------------------------------------------------- */

static void degenerate_samples_are_refused(void **state) {
  (void)state;
  ar_material truth = {.diffuse = {0.4, 0.3, 0.2}, .specular = 0.05, .exponent = 20};
  ar_render_lighting l;
  ar_material_sample *s;
  assert_int_equal(ar_material_experiment(9, 10, 0, false, &truth, &l, &s), AR_OK);
  ar_material_problem *p = NULL;
  assert_int_equal(ar_material_problem_create(&p, s, 0, &l, 1), AR_EINVAL);
  assert_null(p);
  s[3].radiance[1] = NAN;
  assert_int_equal(ar_material_problem_create(&p, s, 10, &l, 1), AR_EINVAL);
  s[3].radiance[1] = 0.1, s[4].view[2] = -s[4].view[2]; /* seen from under the table */
  assert_int_equal(ar_material_problem_create(&p, s, 10, &l, 1), AR_EINVAL);
  s[4].view[2] = -s[4].view[2], s[5].lighting = 1;
  assert_int_equal(ar_material_problem_create(&p, s, 10, &l, 1), AR_EINVAL);
  s[5].lighting = 0, l.lights[0].irradiance[0] = INFINITY;
  assert_int_equal(ar_material_problem_create(&p, s, 10, &l, 1), AR_EINVAL);
  assert_int_equal(ar_material_fit(NULL, NULL, &(ar_material_estimate){0}), AR_EINVAL);
  free(s);
}

static void black_table_fits_black(void **state) {
  (void)state;
  ar_material truth = {.diffuse = {0, 0, 0}, .specular = 0, .exponent = 1};
  ar_render_lighting l;
  ar_material_sample *s;
  assert_int_equal(ar_material_experiment(4, 500, 0, false, &truth, &l, &s), AR_OK);
  ar_material_estimate e;
  fit(s, 500, &l, 3, &e);
  for (int c = 0; c < 3; c++) assert_true(e.material.diffuse[c] < 1e-6);
  assert_true(e.fit.specular < 1e-6);
  assert_false(e.specular_identifiable);
  assert_true(isfinite(e.cost));
  free(s);
}

static void exponents_at_the_bounds_and_a_mirror(void **state) {
  (void)state;
  static const ar_material cases[] = {
      {.diffuse = {0.4, 0.3, 0.2}, .specular = 0.2, .exponent = AR_MATERIAL_N_MIN},
      {.diffuse = {0.4, 0.3, 0.2}, .specular = 0.2, .exponent = AR_MATERIAL_N_MAX},
      {.diffuse = {0, 0, 0}, .specular = 1, .exponent = AR_MATERIAL_N_MAX}, /* a near-perfect mirror */
  };
  for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
    ar_material truth = cases[k];
    ar_render_lighting l;
    ar_material_sample *s;
    assert_int_equal(ar_material_experiment(20 + k, 1000, 0, false, &truth, &l, &s), AR_OK);
    ar_material_estimate e;
    fit(s, 1000, &l, 4, &e);
    printf("rho_d %.3f %.3f %.3f rho_s %.3f n %.4g: fit %.4f %.4f %.4f %.4f %.4g\n", truth.diffuse[0], truth.diffuse[1],
           truth.diffuse[2], truth.specular, truth.exponent, e.fit.diffuse[0], e.fit.diffuse[1], e.fit.diffuse[2],
           e.fit.specular, e.fit.exponent);
    assert_true(fabs(e.fit.specular - truth.specular) < 0.02 * truth.specular);
    assert_true(fabs(log(e.fit.exponent / truth.exponent)) < 0.05);
    for (int c = 0; c < 3; c++) assert_true(fabs(e.fit.diffuse[c] - truth.diffuse[c]) < 0.005);
    free(s);
  }
}

/* >>observations of the table ------------------------------------------------------------------ */

typedef struct table_world {
  ar_camera cam;
  ar_pose T;
  ar_image frame;
  ar_response response;
  ar_render_lighting light;
  ar_scene_desc scene;
} table_world;

/* A camera 0.5 m above the table looking down at (0.1, 0.1), a lamp straight above, an even grey frame. */
static void table_world_make(table_world *w, uint8_t value) {
  memset(w, 0, sizeof *w);
  w->cam = (ar_camera){.model = AR_CAMERA_PINHOLE, .width = 160, .height = 120, .fx = 150, .fy = 150, .cx = 79.5, .cy = 59.5};
  double eye[3] = {0.1, 0.05, 0.5}, target[3] = {0.1, 0.1, 0}, up[3] = {0, 1, 0};
  assert_int_equal(ar_pose_look_at(&w->T, eye, target, up), AR_OK);
  assert_int_equal(ar_image_alloc(&w->frame, AR_PIX_RGB8, 160, 120), AR_OK);
  memset(w->frame.data, value, w->frame.stride * 120);
  for (int c = 0; c < 3; c++)
    for (int z = 0; z < 256; z++) w->response.exposure[c][z] = pow(z / 128.0, 2.2);
  w->light.sh.order = 2;
  w->light.n_lights = 1;
  w->light.lights[0].dir[2] = 1, w->light.lights[0].solid_angle = 0.01, w->light.lights[0].casts_shadow = true;
  for (int c = 0; c < 3; c++) w->light.lights[0].irradiance[c] = 1;
  w->scene.has_table = true;
  w->scene.table_extent[0] = -0.3, w->scene.table_extent[1] = -0.3, w->scene.table_extent[2] = 0.5, w->scene.table_extent[3] = 0.5;
}

static int observe(table_world *w, const double (*excluded)[4], int n_excluded, ar_table_counts *counts) {
  ar_table_view v = {.camera = &w->cam, .T_cam_board = &w->T, .frame = &w->frame, .response = &w->response, .seconds = {0.01, 0.01, 0.01},
                     .lighting = &w->light, .scene = &w->scene, .excluded = excluded, .n_excluded = n_excluded, .stride = 4};
  ar_material_sample *s = NULL;
  int n = 0, cap = 0;
  memset(counts, 0, sizeof *counts);
  assert_int_equal(ar_table_observe(&v, 0, &s, &n, &cap, counts), AR_OK);
  for (int i = 0; i < n; i++) {
    assert_true(s[i].view[2] > 0);
    assert_true(fabs(s[i].radiance[0] - pow(128 / 128.0, 2.2) / 0.01) < 1e-9);
  }
  free(s);
  return n;
}

static void table_pixels_left_out_are_counted(void **state) {
  (void)state;
  table_world w;
  ar_table_counts k;
  table_world_make(&w, 128);
  int all = observe(&w, NULL, 0, &k);
  assert_true(all > 1000 && k.kept == all && k.seen == all);
  /* the board's rectangle: its pixels excluded */
  static const double board[1][4] = {{0.05, 0.05, 0.15, 0.15}};
  int off_board = observe(&w, board, 1, &k);
  assert_true(k.excluded > 30 && off_board == all - k.excluded);
  /* a box standing beside the view's centre: the table within its height of it excluded, its shadow
   * under the lamp overhead inside that margin too, the pixels it hides not seen */
  w.scene.n_phantoms = 1;
  double lo[3] = {0.08, 0.08, 0}, hi[3] = {0.12, 0.12, 0.02};
  memcpy(w.scene.phantoms[0].min, lo, sizeof lo), memcpy(w.scene.phantoms[0].max, hi, sizeof hi);
  observe(&w, NULL, 0, &k);
  assert_true(k.seen < all && k.excluded > 0);
  /* a light low in the sky: the box's long shadow reaches beyond the margin, and is counted */
  double d[3] = {-0.97, 0, 0.243};
  memcpy(w.light.lights[0].dir, d, sizeof d);
  observe(&w, NULL, 0, &k);
  assert_true(k.shadowed > 10);
  w.light.lights[0].casts_shadow = false;
  observe(&w, NULL, 0, &k);
  assert_int_equal(k.shadowed, 0);
  ar_image_free(&w.frame);
  /* every pixel clipped: nothing kept, all counted */
  table_world_make(&w, 255);
  assert_int_equal(observe(&w, NULL, 0, &k), 0);
  assert_true(k.clipped == k.seen && k.seen > 1000);
  ar_image_free(&w.frame);
  table_world_make(&w, 3);
  assert_int_equal(observe(&w, NULL, 0, &k), 0);
  assert_true(k.clipped == k.seen);
  ar_image_free(&w.frame);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(tables_match_the_exact_integral),
      cmocka_unit_test(noise_free_materials_meet_the_targets),
      cmocka_unit_test(camera_noise_stays_below_its_level),
      cmocka_unit_test(same_seed_same_result),
      cmocka_unit_test(no_highlight_is_declared_not_identifiable),
      cmocka_unit_test(even_light_is_declared_not_identifiable),
      cmocka_unit_test(matte_table_has_no_specular),
      cmocka_unit_test(degenerate_samples_are_refused),
      cmocka_unit_test(black_table_fits_black),
      cmocka_unit_test(exponents_at_the_bounds_and_a_mirror),
      cmocka_unit_test(table_pixels_left_out_are_counted),
  };
  return tu_exit_code(cmocka_run_group_tests(tests, NULL, NULL));
}
