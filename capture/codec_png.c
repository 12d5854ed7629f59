/* PNG through libspng: synthetic lossless frames and printable boards. */
#include "arcapture.h"

#include <spng.h>
#include <stdlib.h>
#include <string.h>

int ar_png_encode(const ar_image *img, uint8_t **out, size_t *size) {
  *out = NULL;
  *size = 0;
  if (!img || (img->format != AR_PIX_RGB8 && img->format != AR_PIX_GRAY8)) return AR_EINVAL;
  spng_ctx *ctx = spng_ctx_new(SPNG_CTX_ENCODER);
  if (!ctx) return AR_ENOMEM;
  spng_set_option(ctx, SPNG_ENCODE_TO_BUFFER, 1);
  struct spng_ihdr ihdr = {.width = (uint32_t)img->width, .height = (uint32_t)img->height,
                           .bit_depth = 8,
                           .color_type = img->format == AR_PIX_RGB8 ? SPNG_COLOR_TYPE_TRUECOLOR
                                                                    : SPNG_COLOR_TYPE_GRAYSCALE};
  spng_set_ihdr(ctx, &ihdr);
  int rc = spng_encode_image(ctx, NULL, 0, SPNG_FMT_PNG, SPNG_ENCODE_PROGRESSIVE | SPNG_ENCODE_FINALIZE);
  size_t row = (size_t)img->width * ar_pixel_size(img->format);
  for (int y = 0; !rc && y < img->height; y++) {
    rc = spng_encode_row(ctx, ar_image_at(img, 0, y), row);
    if (rc == SPNG_EOI) rc = 0;
  }
  int err = 0;
  void *buf = rc ? NULL : spng_get_png_buffer(ctx, size, &err);
  spng_ctx_free(ctx);
  if (!buf) return AR_EIO;
  *out = buf;
  return AR_OK;
}

int ar_png_decode(const void *bytes, size_t size, enum ar_pixel_format format, ar_image *img) {
  if (format != AR_PIX_RGB8 && format != AR_PIX_GRAY8) return AR_EINVAL;
  spng_ctx *ctx = spng_ctx_new(0);
  if (!ctx) return AR_ENOMEM;
  spng_set_image_limits(ctx, 16384, 16384);
  struct spng_ihdr ihdr;
  int rc = AR_EDECODE;
  if (spng_set_png_buffer(ctx, bytes, size) || spng_get_ihdr(ctx, &ihdr)) goto done;
  bool grey_source = ihdr.color_type == SPNG_COLOR_TYPE_GRAYSCALE;
  bool gray16 = format == AR_PIX_GRAY8 && ihdr.bit_depth == 16 && grey_source;
  bool luma = format == AR_PIX_GRAY8 && !grey_source; /* libspng's G8 takes grey sources only */
  int fmt = gray16 ? SPNG_FMT_PNG : (format == AR_PIX_RGB8 || luma ? SPNG_FMT_RGB8 : SPNG_FMT_G8);
  size_t out_size;
  if (spng_decoded_image_size(ctx, fmt, &out_size)) goto done;
  bool allocated = !img->data;
  if (allocated) {
    rc = ar_image_alloc(img, format, (int)ihdr.width, (int)ihdr.height);
    if (rc) goto done;
  } else if (img->format != format || img->width != (int)ihdr.width || img->height != (int)ihdr.height ||
             img->stride != (size_t)img->width * ar_pixel_size(format)) {
    rc = AR_EDECODE;
    goto done;
  }
  rc = AR_EDECODE;
  if (gray16) { /* 16-bit grey (as TUM-VI records): libspng gives host-order samples; keep 8 bits */
    uint16_t *wide = malloc(out_size);
    if (wide && spng_decode_image(ctx, wide, out_size, SPNG_FMT_PNG, 0) == 0) {
      for (size_t i = 0; i < out_size / 2; i++) ((uint8_t *)img->data)[i] = (uint8_t)(wide[i] >> 8);
      rc = AR_OK;
    }
    free(wide);
  } else if (luma) { /* colour to grey: Rec. 601 luma, as JPEG's Y */
    uint8_t *rgb = malloc(out_size);
    if (rgb && spng_decode_image(ctx, rgb, out_size, SPNG_FMT_RGB8, 0) == 0) {
      for (size_t i = 0; i < out_size / 3; i++)
        ((uint8_t *)img->data)[i] = (uint8_t)((299 * rgb[3 * i] + 587 * rgb[3 * i + 1] + 114 * rgb[3 * i + 2] + 500) / 1000);
      rc = AR_OK;
    }
    free(rgb);
  } else if (img->stride == (size_t)img->width * ar_pixel_size(format) &&
             spng_decode_image(ctx, img->data, out_size, fmt, 0) == 0) {
    rc = AR_OK;
  }
  if (rc && allocated) ar_image_free(img);
done:
  spng_ctx_free(ctx);
  return rc;
}
