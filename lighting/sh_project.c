/* SH projection of lat-long environment maps, with each texel's exact solid angle. */
#include "arlighting.h"

#include <math.h>
#include <string.h>

void ar_latlong_direction(int width, int height, double u, double v, double dir[3]) {
  double theta = M_PI * (v + 0.5) / height, phi = 2 * M_PI * (u + 0.5) / width;
  dir[0] = sin(theta) * cos(phi);
  dir[1] = sin(theta) * sin(phi);
  dir[2] = cos(theta);
}

void ar_latlong_coords(int width, int height, const double d[3], double *u, double *v) {
  double z = d[2] < -1 ? -1 : (d[2] > 1 ? 1 : d[2]);
  double phi = atan2(d[1], d[0]);
  if (phi < 0) phi += 2 * M_PI;
  *u = phi / (2 * M_PI) * width - 0.5;
  *v = acos(z) / M_PI * height - 0.5;
}

/* The band of row v spans polar angles [pi v / H, pi (v + 1) / H]. */
double ar_latlong_texel_solid_angle(int width, int height, int row) {
  double t0 = M_PI * row / height, t1 = M_PI * (row + 1) / height;
  return 2 * M_PI / width * (cos(t0) - cos(t1));
}

int ar_sh_project_latlong(const ar_image *env, int order, ar_sh *out, long *skipped) {
  memset(out, 0, sizeof *out);
  if (skipped) *skipped = 0;
  if (!env || (env->format != AR_PIX_RGBF && env->format != AR_PIX_RGBAF) || order < 0 ||
      order > AR_SH_MAX_ORDER)
    return AR_EINVAL;
  out->order = order;
  int n = ar_sh_count(order), channels = env->format == AR_PIX_RGBF ? 3 : 4;
  double basis[AR_SH_MAX_COEFFS];
  long bad = 0;
  for (int v = 0; v < env->height; v++) {
    double domega = ar_latlong_texel_solid_angle(env->width, env->height, v);
    const float *row = ar_image_at(env, 0, v);
    for (int u = 0; u < env->width; u++) {
      const float *px = row + (size_t)u * channels;
      if (!(isfinite(px[0]) && isfinite(px[1]) && isfinite(px[2]) && px[0] >= 0 && px[1] >= 0 &&
            px[2] >= 0)) {
        bad++;
        continue;
      }
      double dir[3];
      ar_latlong_direction(env->width, env->height, u, v, dir);
      ar_sh_eval(order, dir, basis);
      for (int i = 0; i < n; i++)
        for (int c = 0; c < 3; c++) out->c[i][c] += basis[i] * px[c] * domega;
    }
  }
  if (skipped) *skipped = bad;
  return AR_OK;
}
