/* A camera's radiometry: exposure, shot and read noise in electrons, response curve, 8 bits. */
#include "synth_internal.h"

#include <math.h>

/* Electrons collected, with noise: Poisson shot noise (normal beyond 30 e-) and Gaussian read. */
static double noisy_electrons(const sensor *s, double electrons, ar_rng *rng) {
  if (!rng) return electrons;
  double shot = electrons < 30 ? ar_rng_poisson(rng, electrons)
                               : electrons + sqrt(electrons) * ar_rng_normal(rng);
  return shot + s->read_noise * ar_rng_normal(rng);
}

void sensor_expose(const sensor *s, const double radiance[3], double seconds, ar_rng *rng,
                   uint8_t out[3]) {
  for (int c = 0; c < 3; c++) {
    double x = radiance[c] * seconds / s->x_sat[c];
    double e = noisy_electrons(s, (x > 0 ? x : 0) * s->full_well, rng);
    double xn = e / s->full_well;
    xn = xn < 0 ? 0 : (xn > 1 ? 1 : xn);
    double value = 255 * pow(xn, 1 / s->gamma[c]);
    out[c] = (uint8_t)lrint(value);
  }
}

double sensor_inverse(const sensor *s, int c, double value) {
  return s->x_sat[c] * pow(value / 255, s->gamma[c]);
}
