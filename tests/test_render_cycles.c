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

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(gap_to_cycles_within_bounds)};
  int failures = cmocka_run_group_tests(tests, NULL, NULL);
  ar_gl_headless_destroy(gl);
  return tu_exit_code(failures);
}
