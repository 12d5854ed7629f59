/* Radiance RGBE (.hdr) files: header lines in any order (the magic need not come first, as such
 * files exist), FORMAT=32-bit_rle_rgbe, EXPOSURE (stored = original x EXPOSURE), the standard
 * "-Y H +X W" orientation, flat or run-length encoded scanlines. A texel is m * 2^(e - 136), as
 * OpenCV's and Walter's rgbe.c decode it. */
#include "arcapture.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_SIDE 16384

typedef struct reader {
  const uint8_t *p, *end;
} reader;

/* Parses the header; leaves r after the resolution line. */
static int parse_header(reader *r, const char *path, int *width, int *height, double *exposure) {
  bool magic = false, format_ok = true;
  *exposure = 1;
  for (int lines = 0; r->p < r->end && lines < 256; lines++) {
    const uint8_t *nl = memchr(r->p, '\n', (size_t)(r->end - r->p));
    if (!nl) break;
    char line[256];
    size_t n = (size_t)(nl - r->p) < sizeof line - 1 ? (size_t)(nl - r->p) : sizeof line - 1;
    memcpy(line, r->p, n);
    line[n] = 0;
    r->p = nl + 1;
    if (n == 0) { /* the blank line ends the header; the resolution follows */
      if (!magic || !format_ok) break;
      nl = memchr(r->p, '\n', (size_t)(r->end - r->p));
      if (!nl) break;
      n = (size_t)(nl - r->p) < sizeof line - 1 ? (size_t)(nl - r->p) : sizeof line - 1;
      memcpy(line, r->p, n);
      line[n] = 0;
      r->p = nl + 1;
      if (sscanf(line, "-Y %d +X %d", height, width) != 2) {
        ar_log(AR_LOG_ERROR, "%s: resolution line '%s' is not '-Y H +X W'", path, line);
        return AR_EFORMAT;
      }
      if (*width < 1 || *height < 1 || *width > MAX_SIDE || *height > MAX_SIDE) {
        ar_log(AR_LOG_ERROR, "%s: size %dx%d is empty or larger than %d a side", path, *width, *height, MAX_SIDE);
        return AR_EFORMAT;
      }
      return AR_OK;
    }
    if (strncmp(line, "#?RADIANCE", 10) == 0 || strncmp(line, "#?RGBE", 6) == 0) magic = true;
    else if (strncmp(line, "FORMAT=", 7) == 0) format_ok = strcmp(line + 7, "32-bit_rle_rgbe") == 0;
    else if (strncmp(line, "EXPOSURE=", 9) == 0) *exposure *= atof(line + 9);
  }
  ar_log(AR_LOG_ERROR, "%s: %s", path, !magic ? "no '#?RADIANCE' line: not a Radiance HDR file"
                                   : !format_ok ? "FORMAT is not 32-bit_rle_rgbe" : "the header is cut");
  return AR_EFORMAT;
}

/* One scanline of RGBE quadruples into rgbe[width * 4]. */
static bool read_scanline(reader *r, int width, uint8_t *rgbe) {
  if (r->end - r->p < 4) return false;
  const uint8_t *p = r->p;
  bool rle = width >= 8 && width < 32768 && p[0] == 2 && p[1] == 2 && !(p[2] & 0x80);
  if (!rle) { /* flat scanline */
    if (r->end - r->p < (ptrdiff_t)width * 4) return false;
    memcpy(rgbe, r->p, (size_t)width * 4);
    r->p += (size_t)width * 4;
    return true;
  }
  if (((p[2] << 8) | p[3]) != width) return false;
  r->p += 4;
  for (int c = 0; c < 4; c++)
    for (int x = 0; x < width;) {
      if (r->p >= r->end) return false;
      int count = *r->p++;
      if (count > 128) { /* a run */
        count -= 128;
        if (x + count > width || r->p >= r->end) return false;
        for (int k = 0; k < count; k++) rgbe[4 * (x + k) + c] = *r->p;
        r->p++;
      } else {
        if (count == 0 || x + count > width || r->end - r->p < count) return false;
        for (int k = 0; k < count; k++) rgbe[4 * (x + k) + c] = r->p[k];
        r->p += count;
      }
      x += count;
    }
  return true;
}

int ar_hdr_read(const char *path, ar_image *img) {
  memset(img, 0, sizeof *img);
  uint8_t *bytes;
  size_t size;
  int rc = ar_input_require(path);
  if (!rc) rc = ar_input_read(path, 0, &bytes, &size);
  if (rc) return rc;
  reader r = {bytes, bytes + size};
  int w, h;
  double exposure;
  rc = parse_header(&r, path, &w, &h, &exposure);
  uint8_t *rgbe = rc ? NULL : malloc((size_t)w * 4);
  if (!rc && !rgbe) rc = AR_ENOMEM;
  if (!rc) rc = ar_image_alloc(img, AR_PIX_RGBF, w, h);
  double scale = exposure > 0 && isfinite(exposure) ? 1 / exposure : 1;
  for (int y = 0; !rc && y < h; y++) {
    if (!read_scanline(&r, w, rgbe)) {
      ar_log(AR_LOG_ERROR, "%s: scanline %d is cut or corrupt", path, y);
      rc = AR_EFORMAT;
      break;
    }
    float *row = ar_image_at(img, 0, y);
    for (int x = 0; x < w; x++) {
      const uint8_t *q = &rgbe[4 * x];
      double f = q[3] ? ldexp(1.0, q[3] - (128 + 8)) * scale : 0;
      for (int c = 0; c < 3; c++) row[3 * x + c] = (float)(q[c] * f);
    }
  }
  free(rgbe);
  free(bytes);
  if (rc) ar_image_free(img);
  return rc;
}

int ar_hdr_image_read(const char *path, ar_image *img) {
  const char *dot = strrchr(path, '.');
  if (dot && (strcmp(dot, ".exr") == 0 || strcmp(dot, ".EXR") == 0)) return ar_exr_read(path, img);
  if (dot && (strcmp(dot, ".hdr") == 0 || strcmp(dot, ".HDR") == 0 || strcmp(dot, ".pic") == 0))
    return ar_hdr_read(path, img);
  memset(img, 0, sizeof *img);
  ar_log(AR_LOG_ERROR, "%s: not an .exr or .hdr file", path);
  return AR_EFORMAT;
}
