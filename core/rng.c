/* Deterministic random numbers: xoshiro256** (Blackman & Vigna 2018) seeded by splitmix64. */
#include "arcore.h"

#include <math.h>

static uint64_t splitmix64(uint64_t *x) {
  uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

void ar_rng_seed(ar_rng *rng, uint64_t seed) {
  for (int i = 0; i < 4; i++) rng->s[i] = splitmix64(&seed);
}

static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

uint64_t ar_rng_next(ar_rng *rng) {
  uint64_t *s = rng->s;
  uint64_t result = rotl(s[1] * 5, 7) * 9;
  uint64_t t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = rotl(s[3], 45);
  return result;
}

double ar_rng_uniform(ar_rng *rng) { return (double)(ar_rng_next(rng) >> 11) * 0x1.0p-53; }

double ar_rng_normal(ar_rng *rng) {
  double u1 = 1.0 - ar_rng_uniform(rng); /* (0, 1]: log is finite */
  double u2 = ar_rng_uniform(rng);
  return sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
}

double ar_rng_poisson(ar_rng *rng, double mean) {
  if (!(mean > 0)) return 0;
  if (mean > 64) {
    double v = mean + sqrt(mean) * ar_rng_normal(rng);
    return v < 0 ? 0 : floor(v + 0.5);
  }
  /* Knuth's multiplication method. */
  double limit = exp(-mean), p = 1.0;
  int k = 0;
  do {
    k++;
    p *= ar_rng_uniform(rng);
  } while (p > limit);
  return k - 1;
}
