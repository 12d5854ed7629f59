/* Response recovery (Debevec & Malik): a bracket photographed through a known camera response
 * (gamma 2.2, sensor noise, 8-bit quantisation) gives that response back, as well as OpenCV's
 * CalibrateDebevec does; brackets it cannot work from are refused with the reason. From a session:
 * a synthetic probe held at each exposure for 12 frames (latency 2) gives its true response back;
 * frames whose exposure is not known (a new one asked for every frame) are never used. */
#include "test_util.h"

#include "arcalib.h"
#include "arsynth.h"

#include <math.h>
#include <stdlib.h>
#include <stdio.h>

enum { W = 240, H = 160, SHOTS = 5 };
static const double gamma_ = 2.2;

/* Scene radiance: a ramp over 9 stops left to right, a different tint per channel, a little
 * brighter towards the bottom. Smooth, so 3x3 neighbourhoods are flat at every exposure. */
static double radiance(int x, int y, int c) {
  static const double tint[3] = {1.0, 0.8, 0.6};
  return tint[c] * exp2(9.0 * x / (W - 1) - 4.5) * (1 + 0.4 * y / (H - 1));
}

/* The camera: z = 255 (E t)^(1/gamma) + noise, rounded and clipped. */
static void photograph(double seconds, ar_rng *rng, ar_image *out) {
  assert_int_equal(ar_image_alloc(out, AR_PIX_RGB8, W, H), AR_OK);
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++)
      for (int c = 0; c < 3; c++) {
        double v = 255 * pow(fmin(1, 0.25 * radiance(x, y, c) * seconds), 1 / gamma_) + 0.5 * ar_rng_normal(rng);
        ((uint8_t *)ar_image_at(out, x, y))[c] = (uint8_t)fmax(0, fmin(255, lround(v)));
      }
}

static const double seconds[SHOTS] = {1.0 / 16, 1.0 / 4, 1, 4, 16};

static void bracket(ar_image *shots, const ar_image **list) {
  ar_rng rng;
  ar_rng_seed(&rng, 7);
  for (int i = 0; i < SHOTS; i++) photograph(seconds[i], &rng, &shots[i]), list[i] = &shots[i];
}

/* Root-mean-square of ln(X(z) / X_true(z)) over z in [lo, hi], with X(128) = 1 for both. */
static double rms_log_error(const double *x, int lo, int hi, double *worst) {
  double sum = 0;
  *worst = 0;
  for (int z = lo; z <= hi; z++) {
    double e = log(x[z] / pow(z / 128.0, gamma_));
    sum += e * e;
    *worst = fmax(*worst, fabs(e));
  }
  return sqrt(sum / (hi - lo + 1));
}

static void recovers_gamma_response(void **state) {
  (void)state;
  ar_image shots[SHOTS];
  const ar_image *list[SHOTS];
  bracket(shots, list);
  double ours[3][256], theirs[3][256];
  assert_int_equal(ar_response_recover(list, seconds, SHOTS, NULL, ours), AR_OK);
  assert_int_equal(ar_cv_calibrate_debevec(list, seconds, SHOTS, 0, theirs), AR_OK);
  for (int c = 0; c < 3; c++) {
    double worst_ours, worst_cv;
    double rms_ours = rms_log_error(ours[c], 20, 235, &worst_ours);
    double rms_cv = rms_log_error(theirs[c], 20, 235, &worst_cv);
    printf("channel %d: ours rms %.4f worst %.4f, OpenCV rms %.4f worst %.4f\n", c, rms_ours, worst_ours, rms_cv,
           worst_cv);
    /* Noise of 0.5 levels on 150 samples x 5 shots averages to well under a level; one level at
     * z = 20 is 2.2/20 = 11% in exposure, at z = 128 under 2%. */
    for (int z = 20; z <= 235; z++) {
      double err = fabs(log(ours[c][z] / pow(z / 128.0, gamma_)));
      assert_true(err <= 0.02 + gamma_ * 0.5 / z);
    }
    assert_true(rms_ours <= 0.02);
    assert_true(rms_ours <= 1.5 * rms_cv + 0.005); /* as good as the reference implementation */
    for (int z = 1; z < 256; z++) assert_true(ours[c][z] > ours[c][z - 1] * 0.999); /* increasing */
  }
  for (int i = 0; i < SHOTS; i++) ar_image_free(&shots[i]);
}

/* Robertson's method, ours and OpenCV's CalibrateRobertson on the same bracket with the same stop
 * (30 steps or a summed change under 0.01): the same curve, and the same accuracy against the truth
 * (poorer than Debevec-Malik's on this noisy bracket: the method's own, see docs/calibration.md). */
static void robertson_matches_opencv(void **state) {
  (void)state;
  ar_image shots[SHOTS];
  const ar_image *list[SHOTS];
  bracket(shots, list);
  double ours[3][256], raw[3][256], theirs[3][256];
  int steps = 0;
  ar_robertson_desc as_is = {.raw = true};
  assert_int_equal(ar_response_recover_robertson(list, seconds, SHOTS, NULL, ours, &steps), AR_OK);
  assert_int_equal(ar_response_recover_robertson(list, seconds, SHOTS, &as_is, raw, NULL), AR_OK);
  assert_int_equal(ar_cv_calibrate_robertson(list, seconds, SHOTS, 0, 0, theirs), AR_OK);
  for (int c = 0; c < 3; c++) {
    double worst_ours, worst_cv, apart = 0;
    double rms_ours = rms_log_error(ours[c], 20, 235, &worst_ours), rms_cv = rms_log_error(theirs[c], 20, 235, &worst_cv);
    for (int z = 20; z <= 235; z++) apart = fmax(apart, fabs(log(raw[c][z] / theirs[c][z])));
    printf("Robertson channel %d (%d steps): ours rms %.4f worst %.4f, OpenCV rms %.4f worst %.4f, apart at most %.4f\n",
           c, steps, rms_ours, worst_ours, rms_cv, worst_cv, apart);
    if (getenv("ARLUX_DEBUG"))
      for (int z = 0; z < 256; z += 15)
        printf("  z %3d ours %.5g raw %.5g theirs %.5g truth %.5g\n", z, ours[c][z], raw[c][z], theirs[c][z], pow(z / 128.0, gamma_));
    assert_true(apart < 0.01); /* the same method: one curve, to 1 %, before ours is made increasing */
    assert_true(rms_ours <= 1.05 * rms_cv + 0.002); /* as accurate as the reference implementation */
    for (int z = 1; z < 256; z++) assert_true(ours[c][z] > ours[c][z - 1]);
  }
  assert_int_equal(ar_response_recover_robertson(list, seconds, 1, NULL, ours, NULL), AR_EINVAL);
  for (int i = 0; i < SHOTS; i++) ar_image_free(&shots[i]);
}

static void refuses_what_it_cannot_use(void **state) {
  (void)state;
  ar_image shots[SHOTS];
  const ar_image *list[SHOTS];
  bracket(shots, list);
  double out[3][256];
  assert_int_equal(ar_response_recover(list, seconds, 1, NULL, out), AR_EINVAL); /* one exposure */
  double bad_times[SHOTS] = {1, 2, 0, 4, 8};
  assert_int_equal(ar_response_recover(list, bad_times, SHOTS, NULL, out), AR_EINVAL); /* time 0 */
  ar_image small;
  assert_int_equal(ar_image_alloc(&small, AR_PIX_RGB8, W / 2, H), AR_OK);
  const ar_image *mixed[2] = {list[0], &small};
  assert_int_equal(ar_response_recover(mixed, seconds, 2, NULL, out), AR_EINVAL); /* sizes differ */
  /* a grey card: flat everywhere, but one level only, so nothing pins the curve's shape */
  ar_image grey[3];
  const ar_image *greys[3];
  for (int i = 0; i < 3; i++) {
    assert_int_equal(ar_image_alloc(&grey[i], AR_PIX_RGB8, W, H), AR_OK);
    for (size_t k = 0; k < (size_t)W * H * 3; k++) ((uint8_t *)grey[i].data)[k] = (uint8_t)(60 + 50 * i);
    greys[i] = &grey[i];
  }
  assert_int_equal(ar_response_recover(greys, seconds, 3, NULL, out), AR_EINVAL);
  for (int i = 0; i < 3; i++) ar_image_free(&grey[i]);
  ar_image_free(&small);
  for (int i = 0; i < SHOTS; i++) ar_image_free(&shots[i]);
}

static void synthesise(const char *dir, int frames, int hold, const char *env) {
  ar_synth_options o = {.out_dir = dir, .preset = "orbit", .seed = 4, .frames = frames, .probe_latency = -1,
                        .probe_hold = hold, .env_file = env, .scene_width = 160}; /* the probe is what counts */
  assert_int_equal(ar_synth_run(&o, NULL, NULL), AR_OK);
}

static void recovers_response_from_a_session(void **state) {
  (void)state;
  const char *shared = tu_shared_data();
  if (!shared) tu_skip("../shared/data is absent (the probe needs a real HDR map's gradients)");
  char env[600], dir[600], truth_path[700];
  snprintf(env, sizeof env, "%s/hdr_envmaps_blender_cc0/city.exr", shared);
  snprintf(dir, sizeof dir, "%s/held", tu_scratch);
  synthesise(dir, 36, 12, env);
  ar_session_stills st;
  assert_int_equal(ar_session_stills_read(dir, "probe", 0, &st), AR_OK);
  assert_int_equal(st.n, 3); /* 500, 2000, 8000 us, each from the frames 8..11 of its hold and later */
  assert_true(fabs(st.seconds[0] - 0.0005) < 1e-12 && fabs(st.seconds[2] - 0.008) < 1e-12);
  for (int i = 0; i < 3; i++) assert_int_equal(st.frames[i], 5);
  const ar_image *list[3] = {&st.images[0], &st.images[1], &st.images[2]};
  double x[3][256];
  assert_int_equal(ar_response_recover(list, st.seconds, 3, NULL, x), AR_OK);
  ar_response truth;
  snprintf(truth_path, sizeof truth_path, "%s/truth/response_probe.csv", dir);
  assert_int_equal(ar_response_load(truth_path, &truth), AR_OK);
  for (int c = 0; c < 3; c++) {
    double sum = 0, worst = 0;
    for (int z = 20; z <= 235; z++) {
      double e = log(x[c][z] / truth.exposure[c][z] * truth.exposure[c][128]);
      sum += e * e, worst = fmax(worst, fabs(e));
    }
    print_message("channel %d: rms ln error %.4f, worst %.4f (z 20..235)\n", c, sqrt(sum / 216), worst);
    /* three exposures of a real map's probe view, 5 frames averaged each: a few per cent */
    assert_true(sqrt(sum / 216) < 0.035 && worst < 0.07);
  }
  ar_session_stills_free(&st);
}

static void unknown_exposures_are_not_used(void **state) {
  (void)state;
  char dir[600];
  snprintf(dir, sizeof dir, "%s/cycling", tu_scratch);
  synthesise(dir, 12, 1, NULL);
  ar_session_stills st;
  assert_int_equal(ar_session_stills_read(dir, "probe", 0, &st), AR_OK);
  assert_int_equal(st.n, 0);
  assert_int_not_equal(ar_session_stills_read(dir, "nonesuch", 0, &st), AR_OK);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(recovers_gamma_response),
      cmocka_unit_test(robertson_matches_opencv),
      cmocka_unit_test(refuses_what_it_cannot_use),
      cmocka_unit_test(recovers_response_from_a_session),
      cmocka_unit_test(unknown_exposures_are_not_used),
  };
  return tu_exit_code(cmocka_run_group_tests(tests, tu_scratch_setup, tu_scratch_teardown));
}
