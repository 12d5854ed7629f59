/* Rigid poses in double precision; cglm's mat4 for the renderer. */
#include "arcore.h"

#include <cglm/cglm.h>
#include <math.h>
#include <string.h>

void ar_pose_identity(ar_pose *T) {
  memset(T, 0, sizeof *T);
  T->R[0] = T->R[4] = T->R[8] = 1;
}

/* Rodrigues' formula, with its series near zero angle. */
void ar_pose_from_rvec(ar_pose *T, const double rvec[3], const double t[3]) {
  double th = sqrt(rvec[0] * rvec[0] + rvec[1] * rvec[1] + rvec[2] * rvec[2]);
  double a, b; /* R = I + a [k]x + b [k]x^2 with k = rvec (unnormalised) */
  if (th < 1e-8) {
    a = 1 - th * th / 6;
    b = 0.5 - th * th / 24;
  } else {
    a = sin(th) / th;
    b = (1 - cos(th)) / (th * th);
  }
  double x = rvec[0], y = rvec[1], z = rvec[2];
  double K[9] = {0, -z, y, z, 0, -x, -y, x, 0}, K2[9];
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++)
      K2[3 * r + c] = K[3 * r] * K[c] + K[3 * r + 1] * K[3 + c] + K[3 * r + 2] * K[6 + c];
  for (int i = 0; i < 9; i++) T->R[i] = (i % 4 == 0 ? 1.0 : 0.0) + a * K[i] + b * K2[i];
  for (int i = 0; i < 3; i++) T->t[i] = t ? t[i] : 0;
}

void ar_pose_to_rvec(const ar_pose *T, double rvec[3]) {
  const double *R = T->R;
  /* sin(th) = |v| / 2 and cos(th) = (trace - 1) / 2: atan2 keeps th exact near 0 and pi. */
  double v[3] = {R[7] - R[5], R[2] - R[6], R[3] - R[1]};
  double th = atan2(sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) / 2, (R[0] + R[4] + R[8] - 1) / 2);
  if (th < 1e-6) { /* sin(th) ~ th: rvec ~ v / 2 */
    for (int i = 0; i < 3; i++) rvec[i] = v[i] / 2;
    return;
  }
  if (M_PI - th < 1e-4) { /* near pi: axis from the diagonal of (R + I) / 2 */
    double d[3] = {(R[0] + 1) / 2, (R[4] + 1) / 2, (R[8] + 1) / 2};
    int i = d[0] > d[1] ? (d[0] > d[2] ? 0 : 2) : (d[1] > d[2] ? 1 : 2);
    double axis[3];
    axis[i] = sqrt(d[i] > 0 ? d[i] : 0);
    axis[(i + 1) % 3] = (R[3 * i + (i + 1) % 3] + R[3 * ((i + 1) % 3) + i]) / (4 * axis[i]);
    axis[(i + 2) % 3] = (R[3 * i + (i + 2) % 3] + R[3 * ((i + 2) % 3) + i]) / (4 * axis[i]);
    double sign = (axis[0] * v[0] + axis[1] * v[1] + axis[2] * v[2]) < 0 ? -1 : 1;
    for (int k = 0; k < 3; k++) rvec[k] = sign * axis[k] * th;
    return;
  }
  double s = th / (2 * sin(th));
  for (int i = 0; i < 3; i++) rvec[i] = v[i] * s;
}

void ar_pose_compose(ar_pose *out, const ar_pose *a, const ar_pose *b) {
  ar_pose r;
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++)
      r.R[3 * i + j] = a->R[3 * i] * b->R[j] + a->R[3 * i + 1] * b->R[3 + j] +
                       a->R[3 * i + 2] * b->R[6 + j];
    r.t[i] = a->R[3 * i] * b->t[0] + a->R[3 * i + 1] * b->t[1] + a->R[3 * i + 2] * b->t[2] +
             a->t[i];
  }
  *out = r;
}

void ar_pose_inverse(ar_pose *out, const ar_pose *T) {
  ar_pose r;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) r.R[3 * i + j] = T->R[3 * j + i];
  for (int i = 0; i < 3; i++)
    r.t[i] = -(r.R[3 * i] * T->t[0] + r.R[3 * i + 1] * T->t[1] + r.R[3 * i + 2] * T->t[2]);
  *out = r;
}

void ar_pose_rotate(const ar_pose *T, const double v[3], double out[3]) {
  double r[3];
  for (int i = 0; i < 3; i++) r[i] = T->R[3 * i] * v[0] + T->R[3 * i + 1] * v[1] + T->R[3 * i + 2] * v[2];
  memcpy(out, r, sizeof r);
}

void ar_pose_apply(const ar_pose *T, const double p[3], double out[3]) {
  ar_pose_rotate(T, p, out);
  for (int i = 0; i < 3; i++) out[i] += T->t[i];
}

static void cross(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

static bool normalize(double v[3]) {
  double n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!(n > 1e-12)) return false;
  for (int i = 0; i < 3; i++) v[i] /= n;
  return true;
}

/* Camera axes in world coordinates: z toward the target, x = z x up... image y points down. */
int ar_pose_look_at(ar_pose *T, const double eye[3], const double target[3], const double up[3]) {
  double z[3] = {target[0] - eye[0], target[1] - eye[1], target[2] - eye[2]}, x[3], y[3];
  if (!normalize(z)) return AR_EINVAL;
  double down[3] = {-up[0], -up[1], -up[2]};
  cross(down, z, x);
  if (!normalize(x)) return AR_EINVAL;
  cross(z, x, y);
  for (int c = 0; c < 3; c++) T->R[c] = x[c], T->R[3 + c] = y[c], T->R[6 + c] = z[c];
  for (int i = 0; i < 3; i++) T->t[i] = -(T->R[3 * i] * eye[0] + T->R[3 * i + 1] * eye[1] + T->R[3 * i + 2] * eye[2]);
  return AR_OK;
}

bool ar_pose_is_valid(const ar_pose *T, double tol) {
  for (int i = 0; i < 9; i++)
    if (!isfinite(T->R[i])) return false;
  for (int i = 0; i < 3; i++)
    if (!isfinite(T->t[i])) return false;
  const double *R = T->R;
  double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
               R[2] * (R[3] * R[7] - R[4] * R[6]);
  if (fabs(det - 1) > tol) return false;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      double d = R[i] * R[j] + R[3 + i] * R[3 + j] + R[6 + i] * R[6 + j];
      if (fabs(d - (i == j)) > tol) return false;
    }
  return true;
}

double ar_pose_rotation_angle(const ar_pose *a, const ar_pose *b) {
  ar_pose ia, rel;
  ar_pose_inverse(&ia, a);
  ar_pose_compose(&rel, &ia, b);
  double rv[3];
  ar_pose_to_rvec(&rel, rv);
  return sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]);
}

double ar_pose_translation_distance(const ar_pose *a, const ar_pose *b) {
  double d[3] = {a->t[0] - b->t[0], a->t[1] - b->t[1], a->t[2] - b->t[2]};
  return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

void ar_pose_to_mat4(const ar_pose *T, float m[4][4]) {
  for (int c = 0; c < 4; c++) /* by hand: cglm's identity wants 16-byte alignment the caller's m may lack */
    for (int r = 0; r < 4; r++) m[c][r] = c == r;
  for (int r = 0; r < 3; r++) {
    for (int c = 0; c < 3; c++) m[c][r] = (float)T->R[3 * r + c];
    m[3][r] = (float)T->t[r];
  }
}

/* One pass of the rotation mean: the weighted mean rotation vector of R_ref^T R_i, applied to R_ref. */
static void mean_rotation_step(const ar_pose *poses, const double *w, int n, ar_pose *ref) {
  double sum[3] = {0, 0, 0}, wsum = 0;
  ar_pose inv;
  ar_pose_inverse(&inv, ref);
  for (int i = 0; i < n; i++) {
    ar_pose rel;
    double rv[3], wi = w ? w[i] : 1;
    ar_pose_compose(&rel, &inv, &poses[i]);
    ar_pose_to_rvec(&rel, rv);
    for (int k = 0; k < 3; k++) sum[k] += wi * rv[k];
    wsum += wi;
  }
  double step[3] = {sum[0] / wsum, sum[1] / wsum, sum[2] / wsum}, zero[3] = {0, 0, 0};
  ar_pose S, out;
  ar_pose_from_rvec(&S, step, zero);
  ar_pose_compose(&out, ref, &S);
  memcpy(ref->R, out.R, sizeof out.R);
}

int ar_pose_mean(const ar_pose *poses, const double *weights, int n, ar_pose *mean, double *spread_rad,
                 double *spread_m) {
  if (!poses || n < 1 || !mean) return AR_EINVAL;
  double wsum = 0;
  for (int i = 0; i < n; i++) {
    if (weights && !(weights[i] > 0)) return AR_EINVAL;
    wsum += weights ? weights[i] : 1;
  }
  *mean = poses[0];
  for (int k = 0; k < 3; k++) {
    mean->t[k] = 0;
    for (int i = 0; i < n; i++) mean->t[k] += (weights ? weights[i] : 1) * poses[i].t[k] / wsum;
  }
  for (int pass = 0; pass < 2; pass++) mean_rotation_step(poses, weights, n, mean);
  double sa = 0, sm = 0;
  for (int i = 0; i < n; i++) {
    double wi = (weights ? weights[i] : 1) / wsum, a = ar_pose_rotation_angle(mean, &poses[i]),
           d = ar_pose_translation_distance(mean, &poses[i]);
    sa += wi * a * a, sm += wi * d * d;
  }
  if (spread_rad) *spread_rad = sqrt(sa);
  if (spread_m) *spread_m = sqrt(sm);
  return AR_OK;
}
