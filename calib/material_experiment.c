/* The paper's material experiment made concrete (ar_material_experiment): a known Phong material,
 * a room's light, samples of a table seen from many directions, exact radiance with camera noise. */
#include "material_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A sky brighter overhead and toward +x (order 4), a window (12 degrees) and a lamp (6 degrees). */
static void room_light(ar_render_lighting *l) {
  memset(l, 0, sizeof *l);
  l->sh.order = 4;
  double Y[AR_SH_MAX_COEFFS];
  for (int v = 0; v < 32; v++)
    for (int u = 0; u < 64; u++) {
      double d[3];
      ar_latlong_direction(64, 32, u, v, d);
      double L = d[2] > 0 ? 0.6 + 0.5 * d[2] + 0.3 * fmax(0, d[0]) : 0.15;
      double w = ar_latlong_texel_solid_angle(64, 32, v);
      ar_sh_eval(4, d, Y);
      static const double tint[3] = {0.9, 1.0, 1.15};
      for (int i = 0; i < ar_sh_count(4); i++)
        for (int c = 0; c < 3; c++) l->sh.c[i][c] += L * tint[c] * Y[i] * w;
    }
  static const double window_dir[3] = {0.766, 0, 0.643}, lamp_dir[3] = {-0.3, 0.5, 0.812};
  double window_omega = 2 * M_PI * (1 - cos(12 * M_PI / 180)), lamp_omega = 2 * M_PI * (1 - cos(6 * M_PI / 180));
  l->n_lights = 2;
  memcpy(l->lights[0].dir, window_dir, sizeof window_dir);
  memcpy(l->lights[1].dir, lamp_dir, sizeof lamp_dir);
  for (int k = 0; k < 2; k++) {
    double n = sqrt(l->lights[k].dir[0] * l->lights[k].dir[0] + l->lights[k].dir[1] * l->lights[k].dir[1] +
                    l->lights[k].dir[2] * l->lights[k].dir[2]);
    for (int i = 0; i < 3; i++) l->lights[k].dir[i] /= n;
  }
  static const double window_L[3] = {9, 10, 11}, lamp_L[3] = {40, 32, 22};
  for (int c = 0; c < 3; c++) l->lights[0].irradiance[c] = window_L[c] * window_omega, l->lights[1].irradiance[c] = lamp_L[c] * lamp_omega;
  l->lights[0].solid_angle = window_omega, l->lights[1].solid_angle = lamp_omega;
  l->lights[0].casts_shadow = l->lights[1].casts_shadow = true;
}

static void random_material(ar_rng *rng, ar_material *m) {
  m->specular = 0.02 + 0.28 * ar_rng_uniform(rng);
  for (int c = 0; c < 3; c++) m->diffuse[c] = fmin(0.05 + 0.65 * ar_rng_uniform(rng), 1 - m->specular);
  m->exponent = exp(log(200) * ar_rng_uniform(rng));
}

/* A view whose mirror direction lies within 25 degrees of the light (half the samples), or any
 * view 10 to 90 degrees above the table. */
static void random_view(ar_rng *rng, const ar_render_lighting *l, int i, double v[3]) {
  for (;;) {
    double d[3];
    if (i % 2 == 0) {
      const double *c = l->lights[(i / 2) % l->n_lights].dir;
      double ct = 1 - ar_rng_uniform(rng) * (1 - cos(25 * M_PI / 180)), st = sqrt(1 - ct * ct), phi = 2 * M_PI * ar_rng_uniform(rng);
      double h[3] = {fabs(c[0]) < 0.9 ? 1 : 0, fabs(c[0]) < 0.9 ? 0 : 1, 0}, a[3], b[3];
      a[0] = c[1] * h[2] - c[2] * h[1], a[1] = c[2] * h[0] - c[0] * h[2], a[2] = c[0] * h[1] - c[1] * h[0];
      double na = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
      for (int k = 0; k < 3; k++) a[k] /= na;
      b[0] = c[1] * a[2] - c[2] * a[1], b[1] = c[2] * a[0] - c[0] * a[2], b[2] = c[0] * a[1] - c[1] * a[0];
      for (int k = 0; k < 3; k++) d[k] = ct * c[k] + st * (cos(phi) * a[k] + sin(phi) * b[k]);
      d[0] = -d[0], d[1] = -d[1]; /* the view is the light's mirror about +z */
    } else {
      double z = sin(10 * M_PI / 180) + (1 - sin(10 * M_PI / 180)) * ar_rng_uniform(rng), phi = 2 * M_PI * ar_rng_uniform(rng);
      double s = sqrt(1 - z * z);
      d[0] = s * cos(phi), d[1] = s * sin(phi), d[2] = z;
    }
    double n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (d[2] / n < sin(5 * M_PI / 180)) continue;
    for (int k = 0; k < 3; k++) v[k] = d[k] / n;
    return;
  }
}

int ar_material_experiment(uint64_t seed, int count, double noise, bool random, ar_material *material,
                           ar_render_lighting *lighting, ar_material_sample **samples) {
  *samples = NULL;
  if (count <= 0 || !(noise >= 0)) return AR_EINVAL;
  ar_rng rng;
  ar_rng_seed(&rng, seed);
  room_light(lighting);
  if (random) random_material(&rng, material);
  material_light L;
  int rc = material_light_build(&L, lighting);
  ar_material_sample *s = rc ? NULL : calloc((size_t)count, sizeof *s);
  if (!rc && !s) rc = AR_ENOMEM;
  for (int i = 0; !rc && i < count; i++) {
    s[i] = (ar_material_sample){.normal = {0, 0, 1}};
    random_view(&rng, lighting, i, s[i].view);
    material_exact(&L, &s[i], material, s[i].radiance);
    for (int c = 0; c < 3; c++) s[i].radiance[c] = fmax(0, s[i].radiance[c] * (1 + noise * ar_rng_normal(&rng)));
  }
  material_light_free(&L);
  if (rc) free(s);
  else *samples = s;
  return rc;
}
