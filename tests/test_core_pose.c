/* Rigid poses: Rodrigues round trips (near 0 and near pi), composition, inverse, look-at, validity,
 * cglm matrices. */
#include "test_util.h"

#include "arcore.h"

#include <math.h>

static void rvec_round_trip(void **state) {
  (void)state;
  ar_rng rng;
  ar_rng_seed(&rng, 7);
  double angles[] = {0, 1e-12, 1e-7, 0.3, 1.5, 3.0, M_PI - 1e-6, M_PI - 1e-9};
  for (size_t a = 0; a < sizeof angles / sizeof angles[0]; a++)
    for (int k = 0; k < 20; k++) {
      double axis[3] = {ar_rng_normal(&rng), ar_rng_normal(&rng), ar_rng_normal(&rng)};
      double n = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
      double rv[3] = {axis[0] / n * angles[a], axis[1] / n * angles[a], axis[2] / n * angles[a]}, back[3];
      ar_pose T;
      ar_pose_from_rvec(&T, rv, NULL);
      assert_true(ar_pose_is_valid(&T, 1e-12));
      ar_pose_to_rvec(&T, back);
      ar_pose U;
      ar_pose_from_rvec(&U, back, NULL);
      /* The same rotation (near pi the vector may flip sign: rotations agree). */
      for (int i = 0; i < 9; i++) assert_true(fabs(T.R[i] - U.R[i]) < 1e-9);
    }
}

static void compose_inverse_identity(void **state) {
  (void)state;
  double rv[3] = {0.2, -0.4, 0.9}, t[3] = {0.1, -2, 3};
  ar_pose T, Ti, I;
  ar_pose_from_rvec(&T, rv, t);
  ar_pose_inverse(&Ti, &T);
  ar_pose_compose(&I, &T, &Ti);
  for (int i = 0; i < 9; i++) assert_true(fabs(I.R[i] - (i % 4 == 0)) < 1e-14);
  for (int i = 0; i < 3; i++) assert_true(fabs(I.t[i]) < 1e-14);
  double p[3] = {0.3, 0.5, -0.7}, q[3], r[3];
  ar_pose_apply(&T, p, q);
  ar_pose_apply(&Ti, q, r);
  for (int i = 0; i < 3; i++) assert_true(fabs(r[i] - p[i]) < 1e-14);
  ar_pose_compose(&T, &T, &Ti); /* aliasing */
  assert_true(ar_pose_rotation_angle(&T, &I) < 1e-12);
  assert_true(ar_pose_translation_distance(&T, &I) < 1e-12);
}

static void look_at_points_the_camera(void **state) {
  (void)state;
  double eye[3] = {0.5, -0.4, 0.6}, target[3] = {0.1, 0.1, 0}, up[3] = {0, 0, 1}, p[3];
  ar_pose T;
  assert_int_equal(ar_pose_look_at(&T, eye, target, up), AR_OK);
  assert_true(ar_pose_is_valid(&T, 1e-12));
  ar_pose_apply(&T, target, p);
  assert_true(fabs(p[0]) < 1e-12 && fabs(p[1]) < 1e-12 && p[2] > 0);
  double above[3] = {target[0], target[1], target[2] + 0.1};
  ar_pose_apply(&T, above, p);
  assert_true(p[1] < 0); /* world up is image up (camera -y) */
  assert_int_equal(ar_pose_look_at(&T, eye, eye, up), AR_EINVAL);
}

static void invalid_poses_are_detected(void **state) {
  (void)state;
  ar_pose T;
  ar_pose_identity(&T);
  assert_true(ar_pose_is_valid(&T, 1e-9));
  T.R[8] = -1; /* a reflection: det = -1 */
  assert_false(ar_pose_is_valid(&T, 1e-6));
  ar_pose_identity(&T);
  T.t[1] = NAN;
  assert_false(ar_pose_is_valid(&T, 1e-6));
  ar_pose_identity(&T);
  T.R[1] = 1e-3; /* not orthonormal */
  assert_false(ar_pose_is_valid(&T, 1e-6));
}

static void mat4_matches_apply(void **state) {
  (void)state;
  double rv[3] = {-0.3, 0.8, 0.1}, t[3] = {1, 2, -3}, p[3] = {0.4, -0.2, 0.9}, q[3];
  ar_pose T;
  ar_pose_from_rvec(&T, rv, t);
  float m[4][4];
  ar_pose_to_mat4(&T, m);
  ar_pose_apply(&T, p, q);
  for (int r = 0; r < 3; r++) {
    double v = m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r];
    assert_true(fabs(v - q[r]) < 1e-5);
  }
  assert_true(m[3][3] == 1 && m[0][3] == 0);
}

/* Poses perturbed symmetrically (+-2 degrees about x and y, +-1 cm) about a known one average back
 * to it (to second order in the perturbation), with the perturbation as the spread. */
static void mean_of_symmetric_poses_is_the_centre(void **state) {
  (void)state;
  double rv[3] = {0.3, -0.6, 0.9}, t[3] = {0.35, 0.09, 0.12}, zero[3] = {0};
  ar_pose centre, poses[4];
  ar_pose_from_rvec(&centre, rv, t);
  const double a = 2 * M_PI / 180, d[4][3] = {{a, 0, 0}, {-a, 0, 0}, {0, a, 0}, {0, -a, 0}};
  for (int i = 0; i < 4; i++) {
    ar_pose delta;
    ar_pose_from_rvec(&delta, d[i], zero);
    ar_pose_compose(&poses[i], &centre, &delta);
    poses[i].t[i / 2] += i % 2 ? -0.01 : 0.01; /* +-x, +-y */
  }
  ar_pose mean;
  double spread_rad, spread_m;
  assert_int_equal(ar_pose_mean(poses, NULL, 4, &mean, &spread_rad, &spread_m), AR_OK);
  assert_true(ar_pose_is_valid(&mean, 1e-9));
  assert_true(ar_pose_rotation_angle(&mean, &centre) < 1e-3 * a);
  assert_true(fabs(spread_rad - a) < 1e-3 * a);
  assert_true(ar_pose_translation_distance(&mean, &centre) < 1e-12);
  assert_true(fabs(spread_m - 0.01) < 1e-12);
  double w[4] = {1, 1, 1, 0};
  assert_int_equal(ar_pose_mean(poses, w, 4, &mean, NULL, NULL), AR_EINVAL); /* weights must be > 0 */
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(rvec_round_trip), cmocka_unit_test(compose_inverse_identity),
      cmocka_unit_test(look_at_points_the_camera), cmocka_unit_test(invalid_poses_are_detected),
      cmocka_unit_test(mat4_matches_apply), cmocka_unit_test(mean_of_symmetric_poses_is_the_centre),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
