/* Drawings over a frame, in software: the calibration's coverage grid and the target's points. */
#include "window.h"

#include <math.h>

int ar_overlay_from_gray(const ar_image *gray, ar_image *rgb8) {
  if (!gray || gray->format != AR_PIX_GRAY8) return AR_EINVAL;
  if (!rgb8->data) {
    int rc = ar_image_alloc(rgb8, AR_PIX_RGB8, gray->width, gray->height);
    if (rc) return rc;
  }
  if (rgb8->format != AR_PIX_RGB8 || rgb8->width != gray->width || rgb8->height != gray->height) return AR_EINVAL;
  for (int y = 0; y < gray->height; y++) {
    const uint8_t *g = ar_image_at(gray, 0, y);
    uint8_t *p = ar_image_at(rgb8, 0, y);
    for (int x = 0; x < gray->width; x++) p[3 * x] = p[3 * x + 1] = p[3 * x + 2] = g[x];
  }
  return AR_OK;
}

void ar_overlay_coverage(ar_image *rgb8, const bool *covered, int cols, int rows) {
  for (int y = 0; y < rgb8->height; y++) {
    uint8_t *p = ar_image_at(rgb8, 0, y);
    int row = y * rows / rgb8->height;
    bool line_y = (y + 1) * rows / rgb8->height != row;
    for (int x = 0; x < rgb8->width; x++, p += 3) {
      int col = x * cols / rgb8->width;
      bool line = line_y || (x + 1) * cols / rgb8->width != col;
      if (line) {
        p[0] /= 3, p[1] /= 3, p[2] /= 3;
        continue;
      }
      if (!covered[row * cols + col]) continue;
      p[0] = (uint8_t)(p[0] * 3 / 4), p[1] = (uint8_t)(p[1] * 3 / 4 + 255 / 4), p[2] = (uint8_t)(p[2] * 3 / 4);
    }
  }
}

void ar_overlay_points(ar_image *rgb8, const double *points, int n) {
  for (int i = 0; i < n; i++) {
    long cx = lround(points[2 * i]), cy = lround(points[2 * i + 1]);
    for (int d = -3; d <= 3; d++) {
      long xy[2][2] = {{cx + d, cy}, {cx, cy + d}};
      for (int k = 0; k < 2; k++) {
        if (xy[k][0] < 0 || xy[k][1] < 0 || xy[k][0] >= rgb8->width || xy[k][1] >= rgb8->height) continue;
        uint8_t *p = ar_image_at(rgb8, (int)xy[k][0], (int)xy[k][1]);
        p[0] = 255, p[1] = 0, p[2] = 0;
      }
    }
  }
}
