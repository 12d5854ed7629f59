/* HDR fusion: accuracy on brackets made from the real HDR maps with a known response and noise,
 * the hard cases (all saturated, all black, bad times, one image, sizes), motion without ghosts,
 * and agreement with OpenCV's MergeDebevec. */
#include "test_util.h"

#include "arcapture.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define GAMMA 2.2
#define X_SAT 1.0
#define FULL_WELL 20000.0 /* electrons at saturation (a 1/2.8" webcam sensor's order) */
#define READ_NOISE 4.0

static void response(ar_response *r) {
  for (int c = 0; c < 3; c++)
    for (int z = 0; z < 256; z++) r->exposure[c][z] = X_SAT * pow(z / 255.0, GAMMA);
}

/* An 8-bit exposure of radiance for t seconds: shot and read noise, the response, rounding. */
static void expose(const ar_image *radiance, double t, ar_rng *rng, ar_image *out) {
  assert_int_equal(ar_image_alloc(out, AR_PIX_RGB8, radiance->width, radiance->height), AR_OK);
  for (int y = 0; y < radiance->height; y++)
    for (int x = 0; x < radiance->width; x++) {
      const float *L = ar_image_at(radiance, x, y);
      uint8_t *o = ar_image_at(out, x, y);
      for (int c = 0; c < 3; c++) {
        double e = fmax(0, L[c]) * t / X_SAT * FULL_WELL;
        if (rng) e += sqrt(e + READ_NOISE * READ_NOISE) * ar_rng_normal(rng);
        double v = 255 * pow(fmin(1, fmax(0, e / FULL_WELL)), 1 / GAMMA);
        o[c] = (uint8_t)lrint(v);
      }
    }
}

static int compare_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Brackets of 3 exposures two stops apart from each real map; the median error over valid pixels. */
static void accuracy_on_real_maps(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent");
  const char *maps[] = {"hdr_envmaps_blender_cc0/city.exr", "hdr_envmaps_blender_cc0/interior.exr",
                        "hdr_envmaps_probulator/uffizi.hdr", "hdr_envmaps_probulator/grace.hdr"};
  ar_response r;
  response(&r);
  ar_rng rng;
  ar_rng_seed(&rng, 12);
  for (int m = 0; m < 4; m++) {
    char path[700];
    snprintf(path, sizeof path, "%s/%s", data, maps[m]);
    ar_image L;
    assert_int_equal(ar_hdr_image_read(path, &L), AR_OK);
    /* the middle exposure puts the median radiance at a fifth of saturation */
    size_t n = (size_t)L.width * L.height * 3, k = 0;
    double *v = malloc(n * sizeof *v);
    for (int y = 0; y < L.height; y++)
      for (int x = 0; x < L.width * 3; x++) v[k++] = fmax(0, ((float *)ar_image_at(&L, 0, y))[x]);
    qsort(v, n, sizeof *v, compare_double);
    double t_mid = 0.2 * X_SAT / fmax(v[n / 2], 1e-6), t[3] = {t_mid / 4, t_mid, t_mid * 4};
    ar_image shots[3], out;
    for (int i = 0; i < 3; i++) expose(&L, t[i], &rng, &shots[i]);
    assert_int_equal(ar_image_alloc(&out, AR_PIX_RGBF, L.width, L.height), AR_OK);
    uint8_t *mask = malloc((size_t)L.width * L.height);
    const ar_image *imgs[3] = {&shots[0], &shots[1], &shots[2]};
    ar_hdr_stats st;
    assert_int_equal(ar_hdr_fuse(imgs, t, 3, &r, NULL, &out, mask, &st), AR_OK);
    k = 0;
    for (int y = 0; y < L.height; y++)
      for (int x = 0; x < L.width; x++) {
        const float *got = ar_image_at(&out, x, y), *want = ar_image_at(&L, x, y);
        for (int c = 0; c < 3; c++) assert_true(isfinite(got[c]));
        if (mask[(size_t)y * L.width + x] != AR_HDR_VALID) continue;
        for (int c = 0; c < 3; c++)
          if (want[c] > 0) v[k++] = fabs(got[c] / want[c] - 1);
      }
    qsort(v, k, sizeof *v, compare_double);
    print_message("%s: median relative error %.3f %% over %zu values; %ld valid, %ld saturated, %ld black, %ld called "
                  "moving\n", maps[m], 100 * v[k / 2], k, st.valid, st.saturated, st.black, st.ghost);
    assert_true(v[k / 2] < 0.01);
    /* nothing moves: shot, read and rounding noise alone must not look like motion */
    assert_true(st.ghost < 0.01 * (st.valid + st.saturated + st.black));
    for (int i = 0; i < 3; i++) ar_image_free(&shots[i]);
    ar_image_free(&out);
    ar_image_free(&L);
    free(mask);
    free(v);
  }
}

static void one_pixel_images(ar_image *imgs, const uint8_t *values, int n) {
  for (int i = 0; i < n; i++) {
    assert_int_equal(ar_image_alloc(&imgs[i], AR_PIX_RGB8, 1, 1), AR_OK);
    memset(imgs[i].data, values[i], 3);
  }
}

static void hard_cases(void **state) {
  (void)state;
  ar_response r;
  response(&r);
  ar_image out, imgs[3];
  assert_int_equal(ar_image_alloc(&out, AR_PIX_RGBF, 1, 1), AR_OK);
  const ar_image *p[3] = {&imgs[0], &imgs[1], &imgs[2]};
  double t[3] = {0.001, 0.004, 0.016};
  uint8_t mask;
  float *L = out.data;
  /* saturated in every exposure: a lower bound from the shortest */
  uint8_t sat[3] = {255, 255, 255};
  one_pixel_images(imgs, sat, 3);
  assert_int_equal(ar_hdr_fuse(p, t, 3, &r, NULL, &out, &mask, NULL), AR_OK);
  assert_int_equal(mask, AR_HDR_SATURATED);
  assert_true(isfinite(L[0]) && fabs(L[0] - r.exposure[0][254] / 0.001) < 1e-3 * L[0]);
  /* black in every exposure: the floor of the longest, never 0/0 */
  uint8_t black[3] = {0, 0, 0};
  for (int i = 0; i < 3; i++) memset(imgs[i].data, 0, 3);
  (void)black;
  assert_int_equal(ar_hdr_fuse(p, t, 3, &r, NULL, &out, &mask, NULL), AR_OK);
  assert_int_equal(mask, AR_HDR_BLACK);
  assert_true(isfinite(L[0]) && L[0] >= 0 && L[0] < r.exposure[0][1] / 0.016);
  /* one uniform image comes back as itself: weights, not averages, at the ends */
  memset(imgs[0].data, 128, 3);
  double one = 0.5;
  assert_int_equal(ar_hdr_fuse(p, &one, 1, &r, NULL, &out, &mask, NULL), AR_OK);
  assert_true(fabs(L[0] - r.exposure[0][128] / 0.5) < 1e-6 * L[0]);
  /* a value of 255 carries no weight: the other exposures decide */
  memset(imgs[0].data, 255, 3), memset(imgs[1].data, 200, 3), memset(imgs[2].data, 255, 3);
  assert_int_equal(ar_hdr_fuse(p, t, 3, &r, NULL, &out, &mask, NULL), AR_OK);
  assert_true(fabs(L[0] - r.exposure[0][200] / 0.004) < 1e-6 * L[0]);
  /* unsorted times are fine; bad ones are refused */
  double unsorted[3] = {0.016, 0.001, 0.004};
  const ar_image *q[3] = {&imgs[2], &imgs[0], &imgs[1]};
  assert_int_equal(ar_hdr_fuse(q, unsorted, 3, &r, NULL, &out, &mask, NULL), AR_OK);
  assert_true(fabs(L[0] - r.exposure[0][200] / 0.004) < 1e-6 * L[0]);
  ar_log_set_level(AR_LOG_SILENT);
  double zero[3] = {0.001, 0, 0.016}, nan[3] = {0.001, NAN, 0.016}, dup[3] = {0.001, 0.001, 0.016};
  assert_int_equal(ar_hdr_fuse(p, zero, 3, &r, NULL, &out, &mask, NULL), AR_EINVAL);
  assert_int_equal(ar_hdr_fuse(p, nan, 3, &r, NULL, &out, &mask, NULL), AR_EINVAL);
  assert_int_equal(ar_hdr_fuse(p, dup, 3, &r, NULL, &out, &mask, NULL), AR_EINVAL);
  assert_int_equal(ar_hdr_fuse(p, t, 0, &r, NULL, &out, &mask, NULL), AR_EINVAL);
  ar_image big;
  assert_int_equal(ar_image_alloc(&big, AR_PIX_RGB8, 2, 1), AR_OK);
  const ar_image *mixed[2] = {&imgs[0], &big};
  assert_int_equal(ar_hdr_fuse(mixed, t, 2, &r, NULL, &out, &mask, NULL), AR_EINVAL);
  ar_log_set_level(AR_LOG_WARN);
  ar_image_free(&big);
  for (int i = 0; i < 3; i++) ar_image_free(&imgs[i]);
  ar_image_free(&out);
}

/* Something bright passes through the long exposure only: those pixels come from the reference. */
static void motion_leaves_no_ghost(void **state) {
  (void)state;
  ar_response r;
  response(&r);
  ar_image L, shots[3], out;
  assert_int_equal(ar_image_alloc(&L, AR_PIX_RGBF, 64, 32), AR_OK);
  for (int y = 0; y < 32; y++)
    for (int x = 0; x < 64; x++) {
      float *p = ar_image_at(&L, x, y);
      p[0] = p[1] = p[2] = (float)(0.5 + x / 64.0);
    }
  double t[3] = {0.05, 0.2, 0.8};
  for (int i = 0; i < 3; i++) expose(&L, t[i], NULL, &shots[i]);
  for (int y = 10; y < 20; y++) /* a dark object in the longest exposure only */
    for (int x = 10; x < 20; x++) memset(ar_image_at(&shots[2], x, y), 30, 3);
  assert_int_equal(ar_image_alloc(&out, AR_PIX_RGBF, 64, 32), AR_OK);
  uint8_t mask[64 * 32];
  const ar_image *p[3] = {&shots[0], &shots[1], &shots[2]};
  ar_hdr_stats st;
  for (int domain = 0; domain < 2; domain++) { /* linear, then log: the same motion test */
    ar_hdr_options o = {.log_domain = domain == 1};
    assert_int_equal(ar_hdr_fuse(p, t, 3, &r, &o, &out, mask, &st), AR_OK);
    int ghosts = 0;
    for (int y = 10; y < 20; y++)
      for (int x = 10; x < 20; x++) {
        const float *got = ar_image_at(&out, x, y), *want = ar_image_at(&L, x, y);
        assert_true(fabs(got[1] / want[1] - 1) < 0.03); /* the background, not a mix with the object */
        ghosts += mask[y * 64 + x] == AR_HDR_GHOST;
      }
    assert_int_equal(ghosts, 100);
    assert_int_equal(st.ghost, 100); /* and nowhere else */
  }
  for (int i = 0; i < 3; i++) ar_image_free(&shots[i]);
  ar_image_free(&out);
  ar_image_free(&L);
}

/* A tripod bracket as a still camera takes it (Debevec's Memorial Church: 16 exposures from 1/1024 s to
 * 32 s), through a camera whose response is a film-like S curve and whose true shutter times are the
 * round 1/1000, 1/500 ... for the nominal powers of two, fused through the default gamma 2.2: the
 * exposures disagree with the response's prediction everywhere, and that is not motion. A real moving
 * thing in one exposure still is. */
static void expose_film(const ar_image *radiance, double t, ar_rng *rng, ar_image *out) {
  assert_int_equal(ar_image_alloc(out, AR_PIX_RGB8, radiance->width, radiance->height), AR_OK);
  for (int y = 0; y < radiance->height; y++)
    for (int x = 0; x < radiance->width; x++) {
      const float *L = ar_image_at(radiance, x, y);
      uint8_t *o = ar_image_at(out, x, y);
      for (int c = 0; c < 3; c++) {
        double e = L[c] * t, v = 255 * pow(e / (e + 0.18), 0.6) + 0.8 * ar_rng_normal(rng);
        o[c] = (uint8_t)lrint(fmin(255, fmax(0, v)));
      }
    }
}

static void static_bracket_through_a_misfit_response_is_not_motion(void **state) {
  (void)state;
  enum { W = 192, H = 96, N = 16 };
  ar_image L, shots[N], out;
  assert_int_equal(ar_image_alloc(&L, AR_PIX_RGBF, W, H), AR_OK);
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) { /* 1e-4 .. 1 across, textured, a window 50x brighter */
      float *p = ar_image_at(&L, x, y);
      double v = 1e-4 * pow(1e4, (double)x / W) * (1 + 0.5 * sin(x / 7.0) * sin(y / 5.0));
      if (x > 120 && x < 150 && y > 20 && y < 50) v *= 50;
      p[0] = (float)v, p[1] = (float)(0.8 * v), p[2] = (float)(0.6 * v);
    }
  const double shutter[N] = {1 / 1000., 1 / 500., 1 / 250., 1 / 125., 1 / 60., 1 / 30., 1 / 15., 1 / 8.,
                             1 / 4.,    1 / 2.,   1,        2,         4,        8,        15,      30};
  double nominal[N];
  ar_rng rng;
  ar_rng_seed(&rng, 29);
  const ar_image *p[N];
  for (int i = 0; i < N; i++) {
    nominal[i] = pow(2, i) / 1024;
    expose_film(&L, shutter[i] * 2.5, &rng, &shots[i]);
    p[i] = &shots[i];
  }
  ar_response gamma;
  ar_response_gamma(&gamma, 2.2);
  assert_int_equal(ar_image_alloc(&out, AR_PIX_RGBF, W, H), AR_OK);
  uint8_t *mask = malloc(W * H);
  ar_hdr_stats st;
  for (int domain = 0; domain < 2; domain++) {
    ar_hdr_options o = {.log_domain = domain == 1};
    assert_int_equal(ar_hdr_fuse(p, nominal, N, &gamma, &o, &out, mask, &st), AR_OK);
    double share = (double)st.ghost / (W * H);
    print_message("%s: static bracket of %d, misfit response and times: %.2f %% called motion\n",
                  domain ? "log" : "linear", N, 100 * share);
    assert_true(share < 0.01); /* before the intensity maps: 52 % */
  }
  /* now something moves through exposure 11 (a quarter of the frame at 3x the radiance there) */
  int reference = st.reference, moved = reference == 11 ? 10 : 11;
  for (int y = 30; y < 70; y++)
    for (int x = 20; x < 60; x++) {
      uint8_t *o = ar_image_at(&shots[moved], x, y);
      for (int c = 0; c < 3; c++) o[c] = (uint8_t)(o[c] < 85 ? 3 * o[c] : 255);
    }
  assert_int_equal(ar_hdr_fuse(p, nominal, N, &gamma, NULL, &out, mask, &st), AR_OK);
  int caught = 0;
  for (int y = 30; y < 70; y++)
    for (int x = 20; x < 60; x++) caught += mask[y * W + x] == AR_HDR_GHOST;
  print_message("a moving patch of 1600 pixels in exposure %d: %d called motion\n", moved, caught);
  assert_true(caught > 1200);
  for (int i = 0; i < N; i++) ar_image_free(&shots[i]);
  ar_image_free(&out), ar_image_free(&L), free(mask);
}

/* On pixels well exposed in every image, ours and OpenCV's MergeDebevec agree. */
static void agrees_with_opencv(void **state) {
  (void)state;
  ar_response r;
  response(&r);
  ar_image L, shots[3], ours, cv;
  assert_int_equal(ar_image_alloc(&L, AR_PIX_RGBF, 128, 64), AR_OK);
  for (int y = 0; y < 64; y++)
    for (int x = 0; x < 128; x++) {
      float *p = ar_image_at(&L, x, y);
      p[0] = (float)(0.6 + 0.4 * sin(x * 0.1)), p[1] = (float)(0.5 + y / 128.0), p[2] = 0.7f;
    }
  double t[3] = {0.3, 0.6, 1.2};
  ar_rng rng;
  ar_rng_seed(&rng, 5);
  for (int i = 0; i < 3; i++) expose(&L, t[i], &rng, &shots[i]);
  ar_image_alloc(&ours, AR_PIX_RGBF, 128, 64);
  ar_image_alloc(&cv, AR_PIX_RGBF, 128, 64);
  const ar_image *p[3] = {&shots[0], &shots[1], &shots[2]};
  assert_int_equal(ar_hdr_fuse(p, t, 3, &r, NULL, &ours, NULL, NULL), AR_OK);
  assert_int_equal(ar_cv_merge_debevec(p, t, 3, (const double (*)[256])r.exposure, 1, &cv), AR_OK);
  /* both in the log domain (as MergeDebevec): the same estimator up to OpenCV's end weights */
  ar_hdr_options log_opt = {.log_domain = true};
  assert_int_equal(ar_hdr_fuse(p, t, 3, &r, &log_opt, &ours, NULL, NULL), AR_OK);
  double worst = 0, *d = malloc(sizeof(double) * 128 * 64 * 3);
  int n = 0;
  for (int y = 0; y < 64; y++)
    for (int x = 0; x < 128; x++)
      for (int c = 0; c < 3; c++) {
        bool inside = true;
        for (int i = 0; i < 3; i++) inside &= ((uint8_t *)ar_image_at(&shots[i], x, y))[c] > 10 && ((uint8_t *)ar_image_at(&shots[i], x, y))[c] < 245;
        if (!inside) continue;
        d[n] = fabs(((float *)ar_image_at(&ours, x, y))[c] / ((float *)ar_image_at(&cv, x, y))[c] - 1);
        worst = fmax(worst, d[n++]);
      }
  qsort(d, (size_t)n, sizeof *d, compare_double);
  print_message("difference from MergeDebevec where every exposure is well exposed: median %.3f %%, worst %.3f %%\n",
                100 * d[n / 2], 100 * worst);
  assert_true(d[n / 2] < 0.005); /* OpenCV's triangle weights are 1, not 0, at the ends: a small spread */
  free(d);
  for (int i = 0; i < 3; i++) ar_image_free(&shots[i]);
  ar_image_free(&ours);
  ar_image_free(&cv);
  ar_image_free(&L);
}

static void response_files(void **state) {
  (void)state;
  char dir[512], path[600];
  tu_make_temp_dir(dir, sizeof dir, "resp");
  snprintf(path, sizeof path, "%s/r.csv", dir);
  FILE *f = fopen(path, "w");
  fprintf(f, "# comment\n#value,r,g,b\n");
  for (int z = 0; z < 256; z++) fprintf(f, "%d,%g,%g,%g\n", z, z * 1.0, z * 2.0, z * 3.0);
  fclose(f);
  ar_response r;
  assert_int_equal(ar_response_load(path, &r), AR_OK);
  assert_true(r.exposure[2][100] == 300);
  f = fopen(path, "w");
  for (int z = 0; z < 255; z++) fprintf(f, "%d,1,1,1\n", z);
  fclose(f);
  ar_log_set_level(AR_LOG_SILENT);
  assert_int_equal(ar_response_load(path, &r), AR_EFORMAT);
  ar_log_set_level(AR_LOG_WARN);
  tu_remove_tree(dir);
}

/* The AVX2 kernel and the plain C kernel give the same floats and classes: widths that leave
 * tails of every length, 1 to 7 exposures, each image the reference in turn (the one with the most
 * well-exposed pixels), moving and clipped pixels, a non-gamma response per channel. */
static void kernels_agree(void **state) {
  (void)state;
  /* without AVX2 both runs take the plain kernel: comparing it with itself would prove nothing */
  if (!__builtin_cpu_supports("avx2")) tu_skip("this CPU has no AVX2: the vector kernel cannot run");
  ar_response r;
  for (int c = 0; c < 3; c++)
    for (int z = 0; z < 256; z++) r.exposure[c][z] = (0.8 + 0.1 * c) * pow(z / 255.0, 2.0 + 0.2 * c) + 1e-4 * z;
  ar_rng rng;
  ar_rng_seed(&rng, 5);
  int widths[] = {1, 2, 3, 7, 8, 37, 130, 515};
  for (int wi = 0; wi < 8; wi++)
    for (int n = 1; n <= 7; n++) {
      int w = widths[wi], h = 15;
      ar_image img[7], a, b;
      const ar_image *p[7];
      double t[7];
      int favoured = (wi + n) % n; /* mostly mid-grey: the reference */
      for (int i = 0; i < n; i++) {
        t[i] = 0.001 * pow(2.5, i);
        assert_int_equal(ar_image_alloc(&img[i], AR_PIX_RGB8, w, h), AR_OK);
        for (int y = 0; y < h; y++) {
          uint8_t *row = ar_image_at(&img[i], 0, y);
          for (int x = 0; x < 3 * w; x++) {
            double u = ar_rng_uniform(&rng);
            int z = u < 0.1 ? 0 : u < 0.2 ? 255 : (int)(256 * ar_rng_uniform(&rng)); /* clipped, random: motion */
            if (i == favoured && u > 0.2) z = 100 + (int)(50 * ar_rng_uniform(&rng));
            row[x] = (uint8_t)(z > 255 ? 255 : z);
          }
        }
        p[i] = &img[i];
      }
      assert_int_equal(ar_image_alloc(&a, AR_PIX_RGBF, w, h), AR_OK);
      assert_int_equal(ar_image_alloc(&b, AR_PIX_RGBF, w, h), AR_OK);
      uint8_t *ma = malloc((size_t)w * h), *mb = malloc((size_t)w * h);
      ar_hdr_stats sa, sb;
      ar_hdr_options fast = {0}, plain = {.portable = true};
      assert_int_equal(ar_hdr_fuse(p, t, n, &r, &fast, &a, ma, &sa), AR_OK);
      assert_int_equal(ar_hdr_fuse(p, t, n, &r, &plain, &b, mb, &sb), AR_OK);
      for (int y = 0; y < h; y++)
        assert_memory_equal(ar_image_at(&a, 0, y), ar_image_at(&b, 0, y), (size_t)w * 3 * sizeof(float));
      assert_memory_equal(ma, mb, (size_t)w * h);
      assert_true(sa.valid == sb.valid && sa.ghost == sb.ghost && sa.saturated == sb.saturated && sa.black == sb.black);
      if (w >= 130) assert_int_equal(sa.reference, favoured);
      assert_int_equal(sa.valid + sa.saturated + sa.black, (long)w * h);
      if (n > 1 && w >= 37) assert_true(sa.ghost > 0); /* the cases were met */
      if (n <= 3 && w >= 37) assert_true(sa.saturated > 0 && sa.black > 0);
      for (int i = 0; i < n; i++) ar_image_free(&img[i]);
      ar_image_free(&a), ar_image_free(&b), free(ma), free(mb);
    }
}

/* Every malloc, calloc and realloc our code makes while counting is on (the test is linked with
 * --wrap for them, so that calls from the libraries come here). */
static bool counting;
static long allocations;
void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t size);
void *__real_realloc(void *p, size_t n);
void *__wrap_malloc(size_t n) {
  allocations += counting;
  return __real_malloc(n);
}
void *__wrap_calloc(size_t n, size_t size) {
  allocations += counting;
  return __real_calloc(n, size);
}
void *__wrap_realloc(void *p, size_t n) {
  allocations += counting;
  return __real_realloc(p, n);
}

/* The live path from a decoded probe frame on: bracketing and fusing 20 brackets (60 frames, 512 x
 * 512) allocate nothing once the bracketer and the fuser are made. */
static void fusing_every_bracket_allocates_nothing(void **state) {
  (void)state;
  ar_response r;
  response(&r);
  enum { S = 512 };
  ar_image L, frames[3];
  assert_int_equal(ar_image_alloc(&L, AR_PIX_RGBF, S, S), AR_OK);
  for (int y = 0; y < S; y++)
    for (int x = 0; x < S; x++) {
      float *p = ar_image_at(&L, x, y);
      p[0] = p[1] = p[2] = (float)(0.2 * pow(50, (double)x / S));
    }
  ar_bracketer *b;
  ar_bracket_desc d = {.width = S, .height = S, .response = &r, .settle_frames = -1};
  assert_int_equal(ar_bracketer_create(&b, &d), AR_OK);
  ar_hdr_fuser *f;
  assert_int_equal(ar_hdr_fuser_create(&f, S, S, &r, NULL), AR_OK);
  const double t[3] = {0.0005, 0.002, 0.008};
  for (int i = 0; i < 3; i++) expose(&L, t[i] / 0.002, NULL, &frames[i]); /* the middle exposure at t = 1 */
  counting = true, allocations = 0; /* the counter sees the library's allocations: making a fuser */
  ar_hdr_fuser *other;
  assert_int_equal(ar_hdr_fuser_create(&other, S, S, &r, NULL), AR_OK);
  counting = false;
  ar_hdr_fuser_destroy(other);
  assert_true(allocations >= 2);
  int fused = 0;
  counting = true, allocations = 0;
  for (int k = 0; k < 200 && fused < 20; k++) {
    int64_t want = ar_bracketer_request(b);
    int i = want == 500 ? 0 : want == 2000 ? 1 : 2;
    ar_frame_meta m;
    ar_frame_meta_init(&m);
    m.sequence = (uint64_t)k;
    ar_bracket out;
    if (ar_bracketer_feed(b, &m, &frames[i], &out) != 1) continue;
    ar_hdr_frame h;
    assert_int_equal(ar_hdr_fuser_fuse(f, out.images, out.seconds, out.count, out.id, 0, &h), AR_OK);
    fused++;
  }
  counting = false;
  print_message("%d brackets fused, %ld allocations\n", fused, allocations);
  assert_int_equal(fused, 20);
  assert_int_equal(allocations, 0);
  ar_hdr_fuser_destroy(f);
  ar_bracketer_destroy(b);
  for (int i = 0; i < 3; i++) ar_image_free(&frames[i]);
  ar_image_free(&L);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(accuracy_on_real_maps),
      cmocka_unit_test(hard_cases),
      cmocka_unit_test(motion_leaves_no_ghost),
      cmocka_unit_test(static_bracket_through_a_misfit_response_is_not_motion),
      cmocka_unit_test(agrees_with_opencv),
      cmocka_unit_test(kernels_agree),
      cmocka_unit_test(fusing_every_bracket_allocates_nothing),
      cmocka_unit_test(response_files),
  };
  return tu_exit_code(cmocka_run_group_tests(tests, NULL, NULL));
}
