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
