/* A recorded frame or a still of either codec: PNG by its signature, JPEG otherwise. */
#include "arcapture.h"

#include <string.h>

int ar_image_decode(const void *bytes, size_t size, enum ar_pixel_format format, ar_image *img, bool *degraded) {
  *degraded = false;
  if (size > 8 && memcmp(bytes, "\x89PNG", 4) == 0) return ar_png_decode(bytes, size, format, img);
  return ar_jpeg_decode(bytes, size, format, img, degraded);
}
