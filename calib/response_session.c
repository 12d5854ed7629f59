/* The exposures of a static scene recorded in a session, for response recovery: frames of known
 * exposure averaged per exposure time. */
#include "calib_internal.h"

#include <stdlib.h>
#include <string.h>

typedef struct accumulator {
  int n;
  int64_t exposure_us[AR_SESSION_STILLS_MAX];
  uint32_t *sum[AR_SESSION_STILLS_MAX]; /* per pixel and channel */
  int frames[AR_SESSION_STILLS_MAX];
  int width, height;
} accumulator;

/* The slot for an exposure, made when new; -1 when there is no room. */
static int slot_for(accumulator *a, int64_t us, const char *dir) {
  for (int i = 0; i < a->n; i++)
    if (a->exposure_us[i] == us) return i;
  if (a->n == AR_SESSION_STILLS_MAX) {
    ar_log(AR_LOG_ERROR, "%s: more than %d exposure times", dir, AR_SESSION_STILLS_MAX);
    return -1;
  }
  a->sum[a->n] = calloc((size_t)a->width * a->height * 3, sizeof(uint32_t));
  if (!a->sum[a->n]) return -1;
  a->exposure_us[a->n] = us;
  return a->n++;
}

static int add_frame(accumulator *a, const ar_image *rgb, int64_t us, const char *dir, const char *name) {
  if (!a->width) a->width = rgb->width, a->height = rgb->height;
  if (rgb->width != a->width || rgb->height != a->height) {
    ar_log(AR_LOG_ERROR, "%s: frame %s is %dx%d, not %dx%d like the first", dir, name, rgb->width, rgb->height, a->width,
           a->height);
    return AR_EFORMAT;
  }
  int k = slot_for(a, us, dir);
  if (k < 0) return a->n == AR_SESSION_STILLS_MAX ? AR_ERANGE : AR_ENOMEM;
  for (int y = 0; y < rgb->height; y++) {
    const uint8_t *src = ar_image_at(rgb, 0, y);
    uint32_t *dst = a->sum[k] + (size_t)y * rgb->width * 3;
    for (int x = 0; x < 3 * rgb->width; x++) dst[x] += src[x];
  }
  a->frames[k]++;
  return AR_OK;
}

/* Each exposure's mean image, rounded, in order of exposure time. */
static int means(accumulator *a, ar_session_stills *out) {
  for (int done = 0; done < a->n; done++) {
    int k = -1;
    for (int i = 0; i < a->n; i++)
      if (a->sum[i] && (k < 0 || a->exposure_us[i] < a->exposure_us[k])) k = i;
    ar_image *img = &out->images[out->n];
    int rc = ar_image_alloc(img, AR_PIX_RGB8, a->width, a->height);
    if (rc) return rc;
    for (int y = 0; y < a->height; y++) {
      uint8_t *dst = ar_image_at(img, 0, y);
      const uint32_t *src = a->sum[k] + (size_t)y * a->width * 3;
      for (int x = 0; x < 3 * a->width; x++) dst[x] = (uint8_t)((src[x] + a->frames[k] / 2) / a->frames[k]);
    }
    out->seconds[out->n] = a->exposure_us[k] * 1e-6;
    out->frames[out->n++] = a->frames[k];
    free(a->sum[k]);
    a->sum[k] = NULL;
  }
  return AR_OK;
}

int ar_session_stills_read(const char *dir, const char *stream, int settle_frames, ar_session_stills *out) {
  memset(out, 0, sizeof *out);
  accumulator a = {0};
  calib_stream s = {0};
  int rc = calib_stream_open(&s, dir, stream ? stream : "probe");
  ar_image rgb = {0};
  ar_recorded_frame f;
  bool known;
  while (!rc && (rc = calib_stream_next(&s, settle_frames > 0 ? settle_frames : 8, AR_PIX_RGB8, &rgb, &f, &known)) == AR_OK)
    if (known) rc = add_frame(&a, &rgb, f.meta.exposure_us, dir, f.filename);
  calib_stream_close(&s);
  ar_image_free(&rgb);
  if (rc == AR_EOF) rc = means(&a, out);
  for (int i = 0; i < a.n; i++) free(a.sum[i]);
  if (rc) ar_session_stills_free(out);
  return rc;
}

void ar_session_stills_free(ar_session_stills *s) {
  for (int i = 0; i < s->n; i++) ar_image_free(&s->images[i]);
  s->n = 0;
}
