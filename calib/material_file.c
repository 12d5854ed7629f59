/* The material estimate as YAML: what a scene file's table.material_file reads, and what a person
 * reads to know how far to trust it. */
#include "arcalib.h"

#include <stdio.h>
#include <string.h>

int ar_material_write(const char *path, const ar_material_estimate *e, const ar_table_counts *counts, int frames) {
  char text[4096];
  const ar_material *m = &e->material, *f = &e->fit;
  int len = snprintf(text, sizeof text,
      "# arlux calib material: the table's Phong material (docs/calibration.md)\n"
      "material:\n"
      "  diffuse: [%.6f, %.6f, %.6f]\n"
      "  specular: %.6f\n"
      "  exponent: %.6g\n"
      "specular_identifiable: %s\n"
      "reason: \"%s\"\n"
      "full_fit:\n"
      "  diffuse: [%.6f, %.6f, %.6f]\n"
      "  specular: %.6f\n"
      "  exponent: %.6g\n"
      "confidence_95:\n"
      "  diffuse: [[%.6f, %.6f], [%.6f, %.6f], [%.6f, %.6f]]\n"
      "  specular: [%.6f, %.6f]\n"
      "  exponent: [%.6g, %.6g]\n"
      "diffuse_linear: [%.6f, %.6f, %.6f]\n"
      "virtual_light: [%.4f, %.4f, %.4f]\n"
      "cost: %.6g\n"
      "rms_relative: %.6g\n"
      "evaluations: %ld\n"
      "frames: %d\n"
      "samples: {seen: %ld, kept: %ld, excluded: %ld, shadowed: %ld, clipped: %ld}\n",
      m->diffuse[0], m->diffuse[1], m->diffuse[2], m->specular, m->exponent, e->specular_identifiable ? "true" : "false",
      e->reason, f->diffuse[0], f->diffuse[1], f->diffuse[2], f->specular, f->exponent, e->ci_diffuse[0][0],
      e->ci_diffuse[0][1], e->ci_diffuse[1][0], e->ci_diffuse[1][1], e->ci_diffuse[2][0], e->ci_diffuse[2][1],
      e->ci_specular[0], e->ci_specular[1], e->ci_exponent[0], e->ci_exponent[1], e->diffuse_linear[0],
      e->diffuse_linear[1], e->diffuse_linear[2], e->virtual_light[0], e->virtual_light[1], e->virtual_light[2], e->cost,
      e->rms_relative, e->evaluations, frames, counts ? counts->seen : 0, counts ? counts->kept : 0,
      counts ? counts->excluded : 0, counts ? counts->shadowed : 0, counts ? counts->clipped : 0);
  if (len < 0 || (size_t)len >= sizeof text) return AR_ERANGE;
  int rc = ar_file_write_atomic(path, text, (size_t)len);
  if (rc) ar_log(AR_LOG_ERROR, "%s: cannot be written (%s)", path, ar_strerror(rc));
  return rc;
}
