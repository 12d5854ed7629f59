/* Real spherical harmonics in Cartesian form: Y_l^m = K_l^m * Pt_l^|m|(z) * {Re, Im}(x + i y)^|m|
 * (times sqrt 2 for m != 0), where Pt_l^m = P_l^m / sin^m(theta) is a polynomial in z. */
#include "arlighting.h"

#include <math.h>

static double normalisation(int l, int m) {
  double ratio = 1; /* (l - m)! / (l + m)! */
  for (int k = l - m + 1; k <= l + m; k++) ratio /= k;
  return sqrt((2 * l + 1) / (4 * M_PI) * ratio);
}

int ar_sh_eval(int order, const double d[3], double *out) {
  if (order < 0 || order > AR_SH_MAX_ORDER) return AR_EINVAL;
  double x = d[0], y = d[1], z = d[2];
  double re = 1, im = 0; /* (x + i y)^m */
  double pmm = 1;        /* Pt_m^m = (2m - 1)!! */
  for (int m = 0; m <= order; m++) {
    if (m > 0) {
      double r = re * x - im * y;
      im = re * y + im * x;
      re = r;
      pmm *= 2 * m - 1;
    }
    double p_prev = 0, p = pmm; /* Pt_{l-1}^m, Pt_l^m starting at l = m */
    for (int l = m; l <= order; l++) {
      if (l == m + 1) {
        p_prev = p;
        p = z * (2 * m + 1) * pmm;
      } else if (l > m + 1) {
        double next = ((2 * l - 1) * z * p - (l + m - 1) * p_prev) / (l - m);
        p_prev = p;
        p = next;
      }
      double k = normalisation(l, m);
      if (m == 0) {
        out[l * (l + 1)] = k * p;
      } else {
        out[l * (l + 1) + m] = M_SQRT2 * k * p * re;
        out[l * (l + 1) - m] = M_SQRT2 * k * p * im;
      }
    }
  }
  return AR_OK;
}

void ar_sh_irradiance(const ar_sh *sh, const double n[3], double rgb[3]) {
  const double c1 = 0.429043, c2 = 0.511664, c3 = 0.743125, c4 = 0.886227, c5 = 0.247708;
  double x = n[0], y = n[1], z = n[2];
  for (int ch = 0; ch < 3; ch++) {
    const double L00 = sh->c[0][ch], L1m1 = sh->c[1][ch], L10 = sh->c[2][ch], L11 = sh->c[3][ch];
    const double L2m2 = sh->c[4][ch], L2m1 = sh->c[5][ch], L20 = sh->c[6][ch];
    const double L21 = sh->c[7][ch], L22 = sh->c[8][ch];
    rgb[ch] = c1 * L22 * (x * x - y * y) + c3 * L20 * z * z + c4 * L00 - c5 * L20 +
              2 * c1 * (L2m2 * x * y + L21 * x * z + L2m1 * y * z) +
              2 * c2 * (L11 * x + L1m1 * y + L10 * z);
  }
}

/* The clamped cosine max(cos, 0) in zonal harmonics, times sqrt(4 pi / (2l + 1)) (R&H 2001, Eq. 8):
 * A_0 = pi, A_1 = 2 pi / 3, odd l > 1: 0, even l: 2 pi (-1)^(l/2 - 1) / ((l + 2)(l - 1)) *
 * l! / (2^l ((l/2)!)^2). */
double ar_sh_cosine_band(int l) {
  if (l == 0) return M_PI;
  if (l == 1) return 2 * M_PI / 3;
  if (l % 2) return 0;
  double ratio = 1; /* l! / (2^l ((l/2)!)^2) */
  for (int k = 1; k <= l / 2; k++) ratio *= (double)(l / 2 + k) / (4.0 * k);
  double sign = (l / 2 - 1) % 2 ? -1 : 1;
  return 2 * M_PI * sign / ((l + 2) * (l - 1)) * ratio;
}

void ar_sh_irradiance_any(const ar_sh *sh, const double n[3], double rgb[3]) {
  double basis[AR_SH_MAX_COEFFS];
  rgb[0] = rgb[1] = rgb[2] = 0;
  if (ar_sh_eval(sh->order, n, basis)) return;
  for (int l = 0; l <= sh->order; l++) {
    double a = ar_sh_cosine_band(l);
    for (int i = l * l; i < (l + 1) * (l + 1); i++)
      for (int c = 0; c < 3; c++) rgb[c] += a * sh->c[i][c] * basis[i];
  }
}

void ar_sh_apply_window(ar_sh *sh, const double *w) {
  for (int l = 0; l <= sh->order; l++)
    for (int i = l * l; i < (l + 1) * (l + 1); i++)
      for (int c = 0; c < 3; c++) sh->c[i][c] *= w[l];
}

/* The windowed kernel K(t) = sum_l w_l A_l (2l + 1) / (4 pi) P_l(t): the irradiance of a unit
 * delta light at angle acos(t). Its minimum over t in [-1, 1] (2001 samples). */
static double kernel_minimum(int order, const double *w) {
  double lowest = INFINITY;
  for (int s = 0; s <= 2000; s++) {
    double t = -1 + s / 1000.0, p0 = 1, p1 = t, k = w[0] * ar_sh_cosine_band(0) / (4 * M_PI);
    if (order >= 1) k += w[1] * ar_sh_cosine_band(1) * 3 / (4 * M_PI) * t;
    for (int l = 2; l <= order; l++) {
      double p2 = ((2 * l - 1) * t * p1 - (l - 1) * p0) / l;
      k += w[l] * ar_sh_cosine_band(l) * (2 * l + 1) / (4 * M_PI) * p2;
      p0 = p1, p1 = p2;
    }
    lowest = fmin(lowest, k);
  }
  return lowest;
}

int ar_sh_dering_window(int order, double *w) {
  if (order < 0 || order > AR_SH_MAX_ORDER) return AR_EINVAL;
  double lo = 0, hi = 1;
  for (int iter = 0; iter < 40; iter++) { /* smallest lambda with a non-negative kernel */
    double lambda = iter == 0 ? 0 : (lo + hi) / 2;
    for (int l = 0; l <= order; l++) w[l] = exp(-lambda * l * (l + 1));
    bool ok = kernel_minimum(order, w) >= 0;
    if (iter == 0 && ok) return AR_OK; /* no window needed */
    if (iter == 0) continue;
    if (ok) hi = lambda;
    else lo = lambda;
  }
  for (int l = 0; l <= order; l++) w[l] = exp(-hi * l * (l + 1));
  return AR_OK;
}
