/* Rotation of SH coefficients band by band. A rotation keeps each band l in itself, so on K >= 2l + 1
 * spread directions d_k the rotated band is the exact least-squares solution of A c' = B c, with
 * A_km = Y_lm(d_k) and B_km = Y_lm(R^T d_k): (A^T A) c' = A^T B c. */
#include "arlighting.h"

#include <math.h>
#include <string.h>

#define MAX_BAND (2 * AR_SH_MAX_ORDER + 1)

/* Directions spread over the sphere (a Fibonacci spiral), generic for every band. */
static void spiral(int n, int k, double d[3]) {
  double z = 1 - (2.0 * k + 1) / n, r = sqrt(fmax(0, 1 - z * z)), phi = k * M_PI * (3 - sqrt(5)) + 0.3;
  d[0] = r * cos(phi), d[1] = r * sin(phi), d[2] = z;
}

/* Solves A x = b (n x n, row-major, destroyed) by Gaussian elimination with partial pivoting. */
static int solve(int n, double A[MAX_BAND][MAX_BAND], double b[MAX_BAND][3]) {
  for (int col = 0; col < n; col++) {
    int piv = col;
    for (int r = col + 1; r < n; r++)
      if (fabs(A[r][col]) > fabs(A[piv][col])) piv = r;
    if (fabs(A[piv][col]) < 1e-12) return AR_EDOMAIN;
    for (int c = 0; c < n; c++) {
      double t = A[col][c];
      A[col][c] = A[piv][c], A[piv][c] = t;
    }
    for (int k = 0; k < 3; k++) {
      double t = b[col][k];
      b[col][k] = b[piv][k], b[piv][k] = t;
    }
    for (int r = 0; r < n; r++) {
      if (r == col) continue;
      double f = A[r][col] / A[col][col];
      for (int c = col; c < n; c++) A[r][c] -= f * A[col][c];
      for (int k = 0; k < 3; k++) b[r][k] -= f * b[col][k];
    }
  }
  for (int r = 0; r < n; r++)
    for (int k = 0; k < 3; k++) b[r][k] /= A[r][r];
  return AR_OK;
}

int ar_sh_rotate(const ar_sh *in, const double R[9], ar_sh *out) {
  ar_sh result;
  memset(&result, 0, sizeof result);
  result.order = in->order;
  double basis[AR_SH_MAX_COEFFS];
  for (int l = 0; l <= in->order; l++) {
    int n = 2 * l + 1, first = l * l, samples = 4 * n;
    double AtA[MAX_BAND][MAX_BAND] = {{0}}, rhs[MAX_BAND][3] = {{0}};
    for (int k = 0; k < samples; k++) {
      double d[3], back[3], a[MAX_BAND], b[3] = {0};
      spiral(samples, k, d);
      for (int i = 0; i < 3; i++) back[i] = R[i] * d[0] + R[3 + i] * d[1] + R[6 + i] * d[2]; /* R^T d */
      ar_sh_eval(l, back, basis);
      for (int c = 0; c < 3; c++)
        for (int m = 0; m < n; m++) b[c] += basis[first + m] * in->c[first + m][c];
      ar_sh_eval(l, d, basis);
      for (int m = 0; m < n; m++) a[m] = basis[first + m];
      for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) AtA[i][j] += a[i] * a[j];
        for (int c = 0; c < 3; c++) rhs[i][c] += a[i] * b[c];
      }
    }
    int rc = solve(n, AtA, rhs);
    if (rc) return rc;
    for (int m = 0; m < n; m++)
      for (int c = 0; c < 3; c++) result.c[first + m][c] = rhs[m][c];
  }
  *out = result;
  return AR_OK;
}
