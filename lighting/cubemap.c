/* Cube maps: face directions, exact texel solid angles, SH projection. */
#include "arlighting.h"

#include <math.h>
#include <string.h>

int ar_cubemap_alloc(ar_cubemap *c, int size) {
  memset(c, 0, sizeof *c);
  if (size < 1 || size > 8192) return AR_EINVAL;
  c->size = size;
  for (int f = 0; f < 6; f++) {
    int rc = ar_image_alloc(&c->faces[f], AR_PIX_RGBF, size, size);
    if (rc) {
      ar_cubemap_free(c);
      return rc;
    }
  }
  return AR_OK;
}

void ar_cubemap_free(ar_cubemap *c) {
  for (int f = 0; f < 6; f++) ar_image_free(&c->faces[f]);
  c->size = 0;
}

void ar_cubemap_direction(int size, int face, double u, double v, double d[3]) {
  double s = 2 * (u + 0.5) / size - 1, t = 2 * (v + 0.5) / size - 1, x, y, z;
  switch (face) {
  case 0: x = 1, y = -t, z = -s; break;
  case 1: x = -1, y = -t, z = s; break;
  case 2: x = s, y = 1, z = t; break;
  case 3: x = s, y = -1, z = -t; break;
  case 4: x = s, y = -t, z = 1; break;
  default: x = -s, y = -t, z = -1; break;
  }
  double n = sqrt(x * x + y * y + z * z);
  d[0] = x / n, d[1] = y / n, d[2] = z / n;
}

/* The face and the texel coordinates (u, v: texel centres at integers) that direction d looks through. */
static int face_of(const double d[3], int size, double *u, double *v) {
  double ax = fabs(d[0]), ay = fabs(d[1]), az = fabs(d[2]), s, t;
  int face;
  if (ax >= ay && ax >= az) face = d[0] > 0 ? 0 : 1, s = (d[0] > 0 ? -d[2] : d[2]) / ax, t = -d[1] / ax;
  else if (ay >= az) face = d[1] > 0 ? 2 : 3, s = d[0] / ay, t = (d[1] > 0 ? d[2] : -d[2]) / ay;
  else face = d[2] > 0 ? 4 : 5, s = (d[2] > 0 ? d[0] : -d[0]) / az, t = -d[1] / az;
  *u = (s + 1) * 0.5 * size - 0.5, *v = (t + 1) * 0.5 * size - 0.5;
  return face;
}

void ar_cubemap_sample(const ar_cubemap *c, const double d[3], double out[3]) {
  double u, v;
  int face = face_of(d, c->size, &u, &v), n = c->size - 1;
  u = fmin(fmax(u, 0), n), v = fmin(fmax(v, 0), n);
  int u0 = (int)floor(u), v0 = (int)floor(v), u1 = u0 < n ? u0 + 1 : n, v1 = v0 < n ? v0 + 1 : n;
  double a = u - u0, b = v - v0;
  const ar_image *f = &c->faces[face];
  const float *p00 = ar_image_at(f, u0, v0), *p10 = ar_image_at(f, u1, v0), *p01 = ar_image_at(f, u0, v1),
              *p11 = ar_image_at(f, u1, v1);
  for (int k = 0; k < 3; k++) out[k] = (1 - b) * ((1 - a) * p00[k] + a * p10[k]) + b * ((1 - a) * p01[k] + a * p11[k]);
}

/* The solid angle of the face rectangle from (0, 0) to (x, y) on the plane at distance 1. */
static double area_element(double x, double y) { return atan2(x * y, sqrt(x * x + y * y + 1)); }

double ar_cubemap_texel_solid_angle(int size, double u, double v) {
  double x0 = 2 * u / size - 1, x1 = 2 * (u + 1) / size - 1, y0 = 2 * v / size - 1, y1 = 2 * (v + 1) / size - 1;
  return area_element(x0, y0) - area_element(x0, y1) - area_element(x1, y0) + area_element(x1, y1);
}

int ar_sh_project_cubemap(const ar_cubemap *c, int order, ar_sh *out, long *skipped) {
  memset(out, 0, sizeof *out);
  if (skipped) *skipped = 0;
  if (!c || c->size < 1 || order < 0 || order > AR_SH_MAX_ORDER) return AR_EINVAL;
  out->order = order;
  int n = ar_sh_count(order);
  double basis[AR_SH_MAX_COEFFS];
  long bad = 0;
  for (int f = 0; f < 6; f++)
    for (int v = 0; v < c->size; v++)
      for (int u = 0; u < c->size; u++) {
        const float *px = ar_image_at(&c->faces[f], u, v);
        if (!(isfinite(px[0]) && isfinite(px[1]) && isfinite(px[2]) && px[0] >= 0 && px[1] >= 0 && px[2] >= 0)) {
          bad++;
          continue;
        }
        double d[3], w = ar_cubemap_texel_solid_angle(c->size, u, v);
        ar_cubemap_direction(c->size, f, u, v, d);
        ar_sh_eval(order, d, basis);
        for (int i = 0; i < n; i++)
          for (int k = 0; k < 3; k++) out->c[i][k] += basis[i] * px[k] * w;
      }
  if (skipped) *skipped = bad;
  return AR_OK;
}
