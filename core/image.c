/* Images with stride: owned buffers and borrowed views; the tonemap for pictures. */
#include "arcore.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

size_t ar_pixel_size(enum ar_pixel_format format) {
  switch (format) {
  case AR_PIX_GRAY8: return 1;
  case AR_PIX_RGB8: return 3;
  case AR_PIX_RGBF: return 3 * sizeof(float);
  case AR_PIX_RGBAF: return 4 * sizeof(float);
  }
  return 0;
}

/* Sizes that fit in memory arithmetic: positive and at most 65536 a side. */
static bool size_ok(int width, int height) {
  return width > 0 && height > 0 && width <= 65536 && height <= 65536;
}

int ar_image_alloc(ar_image *img, enum ar_pixel_format format, int width, int height) {
  memset(img, 0, sizeof *img);
  size_t px = ar_pixel_size(format);
  if (!px || !size_ok(width, height)) return AR_EINVAL;
  img->data = calloc((size_t)width * (size_t)height, px);
  if (!img->data) return AR_ENOMEM;
  img->format = format;
  img->width = width;
  img->height = height;
  img->stride = (size_t)width * px;
  img->owned = true;
  return AR_OK;
}

int ar_image_wrap(ar_image *img, enum ar_pixel_format format, int width, int height, size_t stride,
                  void *data) {
  memset(img, 0, sizeof *img);
  size_t px = ar_pixel_size(format);
  if (!px || !size_ok(width, height) || !data || stride < (size_t)width * px) return AR_EINVAL;
  *img = (ar_image){.format = format, .width = width, .height = height, .stride = stride,
                    .data = data, .owned = false};
  return AR_OK;
}

int ar_image_crop(ar_image *view, const ar_image *src, int x, int y, int width, int height) {
  memset(view, 0, sizeof *view);
  if (!src || !src->data || x < 0 || y < 0 || width <= 0 || height <= 0 ||
      x > src->width - width || y > src->height - height)
    return AR_EINVAL;
  return ar_image_wrap(view, src->format, width, height, src->stride, ar_image_at(src, x, y));
}

void ar_image_free(ar_image *img) {
  if (!img) return;
  if (img->owned) free(img->data);
  memset(img, 0, sizeof *img);
}

static int compare_floats(const void *a, const void *b) {
  float x = *(const float *)a, y = *(const float *)b;
  return (x > y) - (x < y);
}

static uint8_t srgb_byte(double x) {
  x = x <= 0.0031308 ? 12.92 * x : 1.055 * pow(x, 1 / 2.4) - 0.055;
  return (uint8_t)lround(fmin(fmax(x, 0), 1) * 255);
}

int ar_image_tonemap(const ar_image *in, double key, ar_image *out) {
  if (!in || (in->format != AR_PIX_RGBF && in->format != AR_PIX_RGBAF)) return AR_EINVAL;
  int ch = in->format == AR_PIX_RGBF ? 3 : 4;
  size_t n = (size_t)in->width * (size_t)in->height, m = 0;
  float *luma = malloc(sizeof(float) * (n ? n : 1));
  if (!luma) return AR_ENOMEM;
  for (int y = 0; y < in->height; y++) {
    const float *p = ar_image_at(in, 0, y);
    for (int x = 0; x < in->width; x++, p += ch) {
      float l = 0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2];
      if (isfinite(l) && l > 0) luma[m++] = l;
    }
  }
  double median = 1;
  if (m) {
    qsort(luma, m, sizeof *luma, compare_floats);
    median = luma[m / 2];
  }
  free(luma);
  double scale = 0.18 * (key > 0 ? key : 1) / median;
  int rc = ar_image_alloc(out, AR_PIX_RGB8, in->width, in->height);
  for (int y = 0; !rc && y < in->height; y++) {
    const float *p = ar_image_at(in, 0, y);
    uint8_t *q = ar_image_at(out, 0, y);
    for (int x = 0; x < in->width; x++, p += ch, q += 3)
      for (int c = 0; c < 3; c++) {
        double v = isfinite(p[c]) && p[c] > 0 ? p[c] * scale : 0;
        q[c] = srgb_byte(v / (1 + v));
      }
  }
  return rc;
}
