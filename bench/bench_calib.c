/* arlux bench calib: response samples against the recovered curve's error and time, ours against
 * OpenCV's CalibrateDebevec (and Robertson's method against CalibrateRobertson) on the same
 * bracket; calibration views against intrinsics error and time. */
#include "arbench.h"
#include "bench_common.h"

#include "arcalib.h"
#include "arcapture.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

enum { SHOTS = 5 };

/* Worst channel's RMS of ln(X / X_true) over z = 20..235, X_true = z^2.2, both 1 at z = 128. */
static double curve_error(const double (*x)[256]) {
  double worst = 0;
  for (int c = 0; c < 3; c++) {
    double sum = 0;
    for (int z = 20; z <= 235; z++) {
      double e = log(x[c][z] / pow(z / 128.0, 2.2));
      sum += e * e;
    }
    worst = fmax(worst, sqrt(sum / 216));
  }
  return worst;
}

typedef struct response_job {
  const ar_image *const *shots;
  const double *t;
  int samples; /* Robertson: steps */
  bool opencv, robertson;
  double x[3][256];
  int rc;
} response_job;

static void run_response(void *arg) {
  response_job *j = arg;
  ar_response_desc d = {.samples = j->samples};
  ar_robertson_desc rd = {.max_steps = j->samples};
  if (j->robertson)
    j->rc = j->opencv ? ar_cv_calibrate_robertson(j->shots, j->t, SHOTS, j->samples, 0, j->x)
                      : ar_response_recover_robertson(j->shots, j->t, SHOTS, &rd, j->x, NULL);
  else
    j->rc = j->opencv ? ar_cv_calibrate_debevec(j->shots, j->t, SHOTS, j->samples, j->x)
                      : ar_response_recover(j->shots, j->t, SHOTS, &d, j->x);
}

/* Ours and OpenCV's on the same job, one row: the samples (Debevec-Malik) or steps (Robertson)
 * against the curve's error and the time. */
static void response_row(bench_out *b, response_job ours) {
  response_job cv = ours;
  cv.opencv = true;
  double ms = bench_median_ms(run_response, &ours, 3), peer_ms = bench_median_ms(run_response, &cv, 3);
  if (ours.rc || cv.rc) return;
  double err = curve_error((const double (*)[256])ours.x), peer_err = curve_error((const double (*)[256])cv.x);
  bool r = ours.robertson;
  cJSON *row = cJSON_CreateObject();
  cJSON_AddStringToObject(row, "table", r ? "response-robertson" : "response");
  cJSON_AddNumberToObject(row, r ? "steps" : "samples", ours.samples);
  cJSON_AddNumberToObject(row, "error", err);
  cJSON_AddNumberToObject(row, "ms", ms);
  cJSON_AddStringToObject(row, "peer", r ? "opencv-calibraterobertson" : "opencv-calibratedebevec");
  cJSON_AddNumberToObject(row, "peer_error", peer_err);
  cJSON_AddNumberToObject(row, "peer_ms", peer_ms);
  char text[200];
  snprintf(text, sizeof text, "response, %s%3d %s: ours rms ln error %.4f in %.1f ms; %s %.4f in %.1f ms",
           r ? "Robertson " : "", ours.samples, r ? "steps" : "samples", err, ms,
           r ? "CalibrateRobertson" : "CalibrateDebevec", peer_err, peer_ms);
  bench_row(b, row, text);
}

/* The city map at 512x256, 5 exposures 2 stops apart with sensor noise. */
static void response_rows(bench_out *b, const char *data, bool quick) {
  ar_image L, shots[SHOTS];
  if (bench_hdr_scene(data, 512, 256, &L)) return;
  double t[SHOTS];
  const ar_image *p[SHOTS];
  ar_rng rng;
  ar_rng_seed(&rng, 5);
  for (int i = 0; i < SHOTS; i++) {
    t[i] = pow(4, i - 2);
    ar_image_alloc(&shots[i], AR_PIX_RGB8, 512, 256);
    bench_expose(&L, t[i], &rng, &shots[i]);
    p[i] = &shots[i];
  }
  static const int samples[] = {50, 100, 150, 300}, steps[] = {10, 30, 100}; /* 30: OpenCV's default */
  for (int k = 0; k < (quick ? 2 : 4); k++) response_row(b, (response_job){.shots = p, .t = t, .samples = samples[k]});
  for (int k = 0; k < (quick ? 1 : 3); k++) response_row(b, (response_job){.shots = p, .t = t, .samples = steps[k], .robertson = true});
  for (int i = 0; i < SHOTS; i++) ar_image_free(&shots[i]);
  ar_image_free(&L);
}

static const ar_camera truth = {.model = AR_CAMERA_PINHOLE, .width = 640, .height = 480, .fx = 610, .fy = 612.5,
                                .cx = 321.3, .cy = 238.7, .dist = {-0.11, 0.06, 0.0006, -0.0004, -0.01}};

/* n views of an 8x6 grid of 5 cm from random poses 0.35-0.6 m away, tilted up to 40 degrees, aimed
 * up to 10 cm beside its centre; corners with 0.3 px of noise; views not wholly in the image redrawn. */
static void make_views(int n, ar_rng *rng, ar_calib_views *v) {
  *v = (ar_calib_views){.counts = calloc((size_t)n, sizeof(int)), .object = malloc(sizeof(double) * 3 * 48 * n),
                        .image = malloc(sizeof(double) * 2 * 48 * n)};
  int p = 0;
  while (v->views < n) {
    double tilt = 40 * M_PI / 180 * ar_rng_uniform(rng), az = 2 * M_PI * ar_rng_uniform(rng);
    double d = 0.35 + 0.25 * ar_rng_uniform(rng), centre[3] = {0.175, 0.125, 0};
    double aim[3] = {centre[0] + 0.2 * (ar_rng_uniform(rng) - 0.5), centre[1] + 0.2 * (ar_rng_uniform(rng) - 0.5), 0};
    double eye[3] = {centre[0] + d * sin(tilt) * cos(az), centre[1] + d * sin(tilt) * sin(az), d * cos(tilt)};
    double up[3] = {cos(az + 1), sin(az + 1), 0};
    ar_pose T;
    if (ar_pose_look_at(&T, eye, aim, up)) continue;
    int start = p;
    bool inside = true;
    for (int k = 0; k < 48 && inside; k++) {
      double o[3] = {0.05 * (k % 8), 0.05 * (k / 8), 0}, pc[3], px[2];
      ar_pose_apply(&T, o, pc);
      inside = !ar_camera_project(&truth, pc, px) && px[0] >= 0 && px[1] >= 0 && px[0] < 640 && px[1] < 480;
      for (int i = 0; i < 3; i++) v->object[3 * p + i] = o[i];
      v->image[2 * p] = px[0] + 0.3 * ar_rng_normal(rng), v->image[2 * p + 1] = px[1] + 0.3 * ar_rng_normal(rng);
      p++;
    }
    if (inside) v->counts[v->views++] = 48;
    else p = start;
  }
}

typedef struct intrinsics_job {
  const ar_calib_views *views;
  ar_intrinsics_result *result;
  int rc;
} intrinsics_job;

static void run_intrinsics(void *arg) {
  intrinsics_job *j = arg;
  enum ar_log_level level = ar_log_get_level();
  ar_log_set_level(AR_LOG_ERROR); /* dropped views are expected now and then */
  j->rc = ar_intrinsics_calibrate(j->views, 640, 480, &(ar_intrinsics_desc){.model = AR_CAMERA_PINHOLE}, j->result);
  ar_log_set_level(level);
}

static void intrinsics_rows(bench_out *b, bool quick) {
  static const int counts[] = {4, 6, 10, 20, 40};
  ar_intrinsics_result *r = malloc(sizeof *r);
  if (!r) return;
  for (int k = 0; k < (quick ? 3 : 5); k++) {
    double worst = 0, ms = 0;
    enum { TRIALS = 5 };
    for (int trial = 0; trial < TRIALS; trial++) { /* the worst of five sets of views */
      ar_rng rng;
      ar_rng_seed(&rng, 100 + trial);
      ar_calib_views v;
      make_views(counts[k], &rng, &v);
      intrinsics_job j = {&v, r, 0};
      ms += bench_median_ms(run_intrinsics, &j, 3) / TRIALS;
      if (!j.rc) {
        const ar_camera *c = &r->camera;
        double e = fmax(fmax(fabs(c->fx / truth.fx - 1), fabs(c->fy / truth.fy - 1)),
                        fmax(fabs(c->cx / truth.cx - 1), fabs(c->cy / truth.cy - 1)));
        worst = fmax(worst, e);
      } else {
        worst = INFINITY;
      }
      ar_calib_views_free(&v);
    }
    cJSON *row = cJSON_CreateObject();
    cJSON_AddStringToObject(row, "table", "intrinsics");
    cJSON_AddNumberToObject(row, "views", counts[k]);
    cJSON_AddNumberToObject(row, "error", worst);
    cJSON_AddNumberToObject(row, "ms", ms);
    char text[200];
    snprintf(text, sizeof text, "intrinsics, %2d views: worst of fx fy cx cy %.3f %% off (worst of %d sets), %.1f ms",
             counts[k], 100 * worst, TRIALS, ms);
    bench_row(b, row, text);
  }
  free(r);
}

int ar_bench_calib(const char *data, bool quick, bool json) {
  bench_out b;
  bench_begin(&b, "calib", json);
  response_rows(&b, data, quick);
  intrinsics_rows(&b, quick);
  return bench_end(&b);
}
