/* The paper's Phong BRDF: ranges and evaluation; the albedo that bounces light back to a surface. */
#include "arrender.h"

#include <math.h>

int ar_material_validate(const ar_material *m, const char *what) {
  for (int c = 0; c < 3; c++)
    if (!(m->diffuse[c] >= 0 && m->diffuse[c] <= 1) || !(m->diffuse[c] + m->specular <= 1 + 1e-9)) {
      ar_log(AR_LOG_ERROR, "%s: diffuse must lie in 0..1 and diffuse + specular at most 1 per channel (energy)", what);
      return AR_ERANGE;
    }
  if (!(m->specular >= 0 && m->specular <= 1) || !(m->exponent >= 0 && m->exponent <= 1e6)) {
    ar_log(AR_LOG_ERROR, "%s: specular must lie in 0..1 and exponent in 0..1e6", what);
    return AR_ERANGE;
  }
  return AR_OK;
}

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* cos^n of the lobe: 1 for n = 0 whatever the angle (the limit, no pow(0, 0)), 0 behind it. */
static double lobe(double cos_gamma, double n) {
  if (n == 0) return 1;
  return cos_gamma > 0 ? pow(cos_gamma, n) : 0;
}

void ar_phong_eval(const ar_material *m, const double n[3], const double l[3], const double v[3], double out[3]) {
  double cos_i = dot3(n, l);
  if (!(cos_i > 0) || !(dot3(n, v) > 0)) {
    out[0] = out[1] = out[2] = 0;
    return;
  }
  double r[3] = {2 * cos_i * n[0] - l[0], 2 * cos_i * n[1] - l[1], 2 * cos_i * n[2] - l[2]};
  double spec = m->specular * (m->exponent + 2) / (2 * M_PI) * lobe(dot3(r, v), m->exponent);
  for (int c = 0; c < 3; c++) out[c] = (m->diffuse[c] / M_PI + spec) * cos_i;
}

double ar_ao_multibounce(double ao, double albedo) {
  double a = 2.0404 * albedo - 0.3324, b = -4.7951 * albedo + 0.6417, c = 2.7552 * albedo + 0.6903;
  return fmax(ao, ((ao * a + b) * ao + c) * ao);
}

void ar_render_bounce_albedo(const ar_render_scene *s, const ar_render_object *o, bool is_virtual,
                             ar_diffuse_model model, double out[3]) {
  out[0] = out[1] = out[2] = 0;
  if (model == AR_DIFFUSE_TRANSFER_NO_BOUNCE) return;
  if (is_virtual) {
    for (int c = 0; c < 3; c++) out[c] = o->material.diffuse[c];
    return;
  }
  for (int i = 0; s && i < s->n_objects; i++)
    for (int c = 0; c < 3; c++) out[c] += s->objects[i].material.diffuse[c] / s->n_objects;
}
