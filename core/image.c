/* Images with stride: owned buffers and borrowed views. */
#include "arcore.h"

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
