/* The GL renderer against Blender's Cycles: the committed path-traced references of bench/cycles
 * (bench/cycles_reference.py, 512 samples per pixel) on three real maps and two Stanford meshes.
 * The tolerances are the targets where the model meets them and, where it does not yet, the
 * measured gap plus the references' own noise, stated per case (docs/benchmarks.md). */
#include "arbench.h"
#include "arrender.h"
#include "test_util.h"

#include <math.h>
#include <stdio.h>

static ar_gl_headless *gl;

static void gap_to_cycles_within_bounds(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent: the maps and meshes of the Cycles references");
  if (!gl && ar_gl_headless_create(&gl)) tu_skip("no headless OpenGL 4.3 context on this machine");
  for (int i = 0; i < ar_cycles_n_cases; i++) {
    ar_cycles_gap g;
    assert_int_equal(ar_cycles_measure(ARLUX_SOURCE_DIR, data, &ar_cycles_cases[i], 0, NULL, &g), AR_OK);
    print_message("%-10s %-22s object mean %.3f p90 %.3f bias %+.3f, shadow ratio MAE %.3f (%d / %d px)\n",
                  ar_cycles_cases[i].map, ar_cycles_cases[i].mesh, g.object_mean, g.object_p90, g.object_bias,
                  g.shadow_mae, g.object_pixels, g.table_pixels);
    assert_true(g.object_pixels > 300);
    assert_true(g.table_pixels > 1000);
    assert_true(g.object_mean <= ar_cycles_cases[i].max_object_mean);
    assert_true(g.object_p90 <= ar_cycles_cases[i].max_object_p90);
    assert_true(g.shadow_mae <= ar_cycles_cases[i].max_shadow_mae);
  }
}

/* What the transfer buys: over the six cases, the table's shadow-ratio error at most 0.6 of the
 * paper's SH x AO (with Jimenez's multi-bounce fit: its best), the object's no worse; and its bounce is
 * what does it (the open part alone stays near SH x AO). */
static void transfer_beats_sh_times_ao(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent: the maps and meshes of the Cycles references");
  if (!gl && ar_gl_headless_create(&gl)) tu_skip("no headless OpenGL 4.3 context on this machine");
  ar_cycles_variant models[3] = {ar_cycles_default, ar_cycles_default, ar_cycles_default};
  models[1].diffuse = AR_DIFFUSE_AO, models[2].diffuse = AR_DIFFUSE_TRANSFER_NO_BOUNCE;
  double shadow[3] = {0}, object[3] = {0};
  for (int k = 0; k < 3; k++)
    for (int i = 0; i < ar_cycles_n_cases; i++) {
      ar_cycles_gap g;
      assert_int_equal(ar_cycles_measure(ARLUX_SOURCE_DIR, data, &ar_cycles_cases[i], 0, &models[k], &g), AR_OK);
      shadow[k] += g.shadow_mae / ar_cycles_n_cases, object[k] += g.object_mean / ar_cycles_n_cases;
    }
  print_message("shadow ratio MAE: transfer %.3f, SH x AO %.3f, no bounce %.3f; object mean %.3f, %.3f, %.3f\n", shadow[0],
                shadow[1], shadow[2], object[0], object[1], object[2]);
  assert_true(shadow[0] <= 0.6 * shadow[1]);
  assert_true(object[0] <= object[1]);
  assert_true(shadow[2] > 0.8 * shadow[1]);
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(gap_to_cycles_within_bounds), cmocka_unit_test(transfer_beats_sh_times_ao)};
  int failures = cmocka_run_group_tests(tests, NULL, NULL);
  ar_gl_headless_destroy(gl);
  return tu_exit_code(failures);
}
