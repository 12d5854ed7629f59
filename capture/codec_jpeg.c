/* MJPEG frames through TurboJPEG. A first pass stops on warnings (a cut or corrupt scan); if it
 * fails with a warning, a second, tolerant pass decodes what there is and marks it degraded. */
#include "arcapture.h"

#include <stdlib.h>
#include <string.h>
#include <turbojpeg.h>

/* Refuse absurd headers before allocating (a 16-bit size field allows 65535 x 65535). */
#define MAX_SIDE 16384

static int prepare_output(ar_image *img, enum ar_pixel_format format, int w, int h) {
  if (!img->data) return ar_image_alloc(img, format, w, h);
  if (img->format != format || img->width != w || img->height != h) {
    ar_log(AR_LOG_WARN, "jpeg: frame is %dx%d, the buffer %dx%d", w, h, img->width, img->height);
    return AR_EDECODE;
  }
  return AR_OK;
}

int ar_jpeg_header(const void *bytes, size_t size, int *w, int *h) {
  if (!bytes || size < 4 || size > (1u << 30)) return AR_EDECODE;
  tjhandle tj = tjInitDecompress();
  if (!tj) return AR_ENOMEM;
  int subsamp, colorspace;
  int rc = tjDecompressHeader3(tj, bytes, (unsigned long)size, w, h, &subsamp, &colorspace) == 0 && *w > 0 && *h > 0
               ? AR_OK
               : AR_EDECODE;
  tjDestroy(tj);
  return rc;
}

int ar_jpeg_decode(const void *bytes, size_t size, enum ar_pixel_format format, ar_image *img,
                   bool *degraded) {
  *degraded = false;
  if (!bytes || size < 4 || size > (1u << 30)) return AR_EDECODE;
  if (format != AR_PIX_RGB8 && format != AR_PIX_GRAY8) return AR_EINVAL;
  tjhandle tj = tjInitDecompress();
  if (!tj) return AR_ENOMEM;
  int w, h, subsamp, colorspace, rc = AR_OK;
  bool allocated = false;
  if (tjDecompressHeader3(tj, bytes, (unsigned long)size, &w, &h, &subsamp, &colorspace) != 0 ||
      w <= 0 || h <= 0 || w > MAX_SIDE || h > MAX_SIDE) {
    rc = AR_EDECODE;
    goto done;
  }
  allocated = !img->data;
  rc = prepare_output(img, format, w, h);
  if (rc) goto done;
  int pf = format == AR_PIX_RGB8 ? TJPF_RGB : TJPF_GRAY;
  int flags = TJFLAG_STOPONWARNING | TJFLAG_LIMITSCANS;
  if (tjDecompress2(tj, bytes, (unsigned long)size, img->data, w, (int)img->stride, h, pf, flags) == 0)
    goto done;
  if (tjGetErrorCode(tj) != TJERR_WARNING) {
    rc = AR_EDECODE;
    goto done;
  }
  *degraded = true;
  if (tjDecompress2(tj, bytes, (unsigned long)size, img->data, w, (int)img->stride, h, pf,
                    TJFLAG_LIMITSCANS) != 0 &&
      tjGetErrorCode(tj) != TJERR_WARNING)
    rc = AR_EDECODE;
done:
  tjDestroy(tj);
  if (rc && allocated) ar_image_free(img); /* what this call allocated goes with its failure */
  return rc;
}

int ar_jpeg_encode(const ar_image *img, int quality, uint8_t **out, size_t *size) {
  *out = NULL;
  *size = 0;
  if (!img || (img->format != AR_PIX_RGB8 && img->format != AR_PIX_GRAY8) || quality < 1 ||
      quality > 100)
    return AR_EINVAL;
  tjhandle tj = tjInitCompress();
  if (!tj) return AR_ENOMEM;
  unsigned char *buf = NULL;
  unsigned long len = 0;
  bool gray = img->format == AR_PIX_GRAY8;
  int rc = tjCompress2(tj, img->data, img->width, (int)img->stride, img->height,
                       gray ? TJPF_GRAY : TJPF_RGB, &buf, &len, gray ? TJSAMP_GRAY : TJSAMP_422,
                       quality, TJFLAG_ACCURATEDCT);
  tjDestroy(tj);
  if (rc != 0) {
    tjFree(buf);
    return AR_EIO;
  }
  *out = malloc(len);
  if (*out) memcpy(*out, buf, len), *size = len;
  tjFree(buf);
  return *out ? AR_OK : AR_ENOMEM;
}
