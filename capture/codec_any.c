/* A recorded frame or a still of either codec: PNG by its signature, JPEG otherwise. */
#include "arcapture.h"

#include <linux/videodev2.h>

#include <string.h>

int ar_image_decode(const void *bytes, size_t size, enum ar_pixel_format format, ar_image *img, bool *degraded) {
  *degraded = false;
  if (size > 8 && memcmp(bytes, "\x89PNG", 4) == 0) return ar_png_decode(bytes, size, format, img);
  return ar_jpeg_decode(bytes, size, format, img, degraded);
}

int ar_frame_header(const char *pixel_format, const void *bytes, size_t size, int *w, int *h) {
  const uint8_t *b = bytes;
  if (strcmp(pixel_format, "PNG") == 0) { /* the signature, then IHDR's width and height (big-endian) */
    if (size < 24 || memcmp(b, "\x89PNG\r\n\x1a\n", 8) != 0 || memcmp(b + 12, "IHDR", 4) != 0) return AR_EDECODE;
    *w = (int)((uint32_t)b[16] << 24 | (uint32_t)b[17] << 16 | (uint32_t)b[18] << 8 | b[19]);
    *h = (int)((uint32_t)b[20] << 24 | (uint32_t)b[21] << 16 | (uint32_t)b[22] << 8 | b[23]);
    return *w > 0 && *h > 0 ? AR_OK : AR_EDECODE;
  }
  if (strcmp(pixel_format, "MJPG") == 0) return ar_jpeg_header(bytes, size, w, h);
  size_t per_pixel = strcmp(pixel_format, "YUYV") == 0 ? 2 : 1; /* rows of at least w pixels, padded or not */
  return *w > 0 && *h > 0 && size % (size_t)*h == 0 && size / (size_t)*h >= (size_t)*w * per_pixel ? AR_OK : AR_EDECODE;
}

/* BT.601 limited range (as UVC cameras send YUYV) to 8-bit RGB. */
static uint8_t clamp8(double v) { return (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v + 0.5); }

static void yuv_to_rgb(int y, int u, int v, uint8_t out[3]) {
  double c = 1.164 * (y - 16);
  out[0] = clamp8(c + 1.596 * (v - 128));
  out[1] = clamp8(c - 0.392 * (u - 128) - 0.813 * (v - 128));
  out[2] = clamp8(c + 2.017 * (u - 128));
}

static void yuyv_row(const uint8_t *src, int width, enum ar_pixel_format format, uint8_t *dst) {
  for (int x = 0; x < width; x++) {
    int y = src[2 * x], u = src[4 * (x / 2) + 1], v = src[4 * (x / 2) + 3];
    if (format == AR_PIX_GRAY8) dst[x] = clamp8(1.164 * (y - 16));
    else yuv_to_rgb(y, u, v, dst + 3 * x);
  }
}

static void grey_row(const uint8_t *src, int width, enum ar_pixel_format format, uint8_t *dst) {
  if (format == AR_PIX_GRAY8) memcpy(dst, src, (size_t)width);
  else
    for (int x = 0; x < width; x++) dst[3 * x] = dst[3 * x + 1] = dst[3 * x + 2] = src[x];
}

/* The raw formats: rows of stride bytes, checked against the size the driver gave. */
static int decode_raw(bool yuyv, int width, int height, size_t stride, const uint8_t *bytes, size_t size,
                      enum ar_pixel_format format, ar_image *img) {
  size_t row = (size_t)width * (yuyv ? 2 : 1);
  if (stride == 0 && height > 0) stride = size / (size_t)height; /* a recorded frame: the driver's rows */
  if (width < 1 || height < 1 || (yuyv && width % 2) || stride < row || size < stride * (height - 1) + row)
    return AR_EDECODE;
  if (!img->data) {
    int rc = ar_image_alloc(img, format, width, height);
    if (rc) return rc;
  } else if (img->format != format || img->width != width || img->height != height) {
    return AR_EINVAL;
  }
  for (int y = 0; y < height; y++) {
    uint8_t *dst = ar_image_at(img, 0, y);
    if (yuyv) yuyv_row(bytes + (size_t)y * stride, width, format, dst);
    else grey_row(bytes + (size_t)y * stride, width, format, dst);
  }
  return AR_OK;
}

int ar_frame_decode(const char *pixel_format, int width, int height, size_t stride, const void *bytes, size_t size,
                    enum ar_pixel_format format, ar_image *img, bool *degraded) {
  *degraded = false;
  if (!pixel_format || !bytes || (format != AR_PIX_RGB8 && format != AR_PIX_GRAY8)) return AR_EINVAL;
  if (strcmp(pixel_format, "YUYV") == 0 || strcmp(pixel_format, "GREY") == 0)
    return decode_raw(pixel_format[0] == 'Y', width, height, stride, bytes, size, format, img);
  if (strcmp(pixel_format, "MJPG") && strcmp(pixel_format, "PNG")) return AR_EFORMAT;
  bool preallocated = img->data != NULL;
  int rc = ar_image_decode(bytes, size, format, img, degraded);
  if (rc || (width <= 0 && height <= 0) || (img->width == width && img->height == height)) return rc;
  if (!preallocated) ar_image_free(img);
  return AR_EDECODE; /* not the negotiated size: dropped (FAULTS.md) */
}

const char *ar_fourcc_name(uint32_t fourcc, char out[5]) {
  for (int i = 0; i < 4; i++) out[i] = (char)(fourcc >> (8 * i) & 0xff);
  out[4] = 0;
  return out;
}

const char *ar_fourcc_extension(uint32_t fourcc) {
  return fourcc == V4L2_PIX_FMT_MJPEG ? "jpg" : fourcc == V4L2_PIX_FMT_YUYV ? "yuyv" : fourcc == V4L2_PIX_FMT_GREY ? "grey" : "raw";
}
