/* Board layouts: Kalibr AprilGrids, tag corners, the board file. */
#include "artracking.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int ar_board_make_grid(ar_board *b, const char *family, int border_bits, int cols, int rows,
                       double tag_size, double spacing, int first_id) {
  memset(b, 0, sizeof *b);
  if (cols < 1 || rows < 1 || cols > AR_BOARD_MAX_TAGS || rows > AR_BOARD_MAX_TAGS / cols || !(tag_size > 0) ||
      !(spacing >= 0) || first_id < 0 || first_id > INT32_MAX - cols * rows || (border_bits != 1 && border_bits != 2))
    return AR_EINVAL;
  snprintf(b->family, sizeof b->family, "%s", family ? family : "tag36h11");
  b->border_bits = border_bits;
  b->grid_cols = cols, b->grid_rows = rows, b->grid_first_id = first_id;
  b->grid_tag_size = tag_size, b->grid_spacing = spacing;
  double pitch = tag_size * (1 + spacing);
  for (int r = 0; r < rows; r++)
    for (int c = 0; c < cols; c++) {
      ar_board_tag *t = &b->tags[b->n_tags++];
      t->id = first_id + r * cols + c;
      t->center[0] = c * pitch + tag_size / 2;
      t->center[1] = r * pitch + tag_size / 2;
      t->size = tag_size;
      t->rotation = 0;
    }
  return AR_OK;
}

void ar_board_tag_corners(const ar_board *b, int i, double corners[4][3]) {
  const ar_board_tag *t = &b->tags[i];
  static const double unit[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  double c = cos(t->rotation), s = sin(t->rotation), h = t->size / 2;
  for (int k = 0; k < 4; k++) {
    double x = unit[k][0] * h, y = unit[k][1] * h;
    corners[k][0] = t->center[0] + c * x - s * y;
    corners[k][1] = t->center[1] + s * x + c * y;
    corners[k][2] = 0;
  }
}

void ar_board_bounds(const ar_board *b, double bounds[4]) {
  bounds[0] = bounds[1] = INFINITY;
  bounds[2] = bounds[3] = -INFINITY;
  for (int i = 0; i < b->n_tags; i++) {
    double c[4][3];
    ar_board_tag_corners(b, i, c);
    for (int k = 0; k < 4; k++) {
      bounds[0] = fmin(bounds[0], c[k][0]), bounds[1] = fmin(bounds[1], c[k][1]);
      bounds[2] = fmax(bounds[2], c[k][0]), bounds[3] = fmax(bounds[3], c[k][1]);
    }
  }
}

int ar_board_to_yaml(const ar_board *b, char **text) {
  *text = NULL;
  size_t cap = 512 + (size_t)b->n_tags * 120;
  char *buf = malloc(cap);
  if (!buf) return AR_ENOMEM;
  size_t n = 0;
  n += (size_t)snprintf(buf + n, cap - n, "# arlux board file (Kalibr AprilGrid keys, metres)\n");
  if (b->grid_cols > 0) {
    n += (size_t)snprintf(buf + n, cap - n,
                          "target_type: aprilgrid\ntagCols: %d\ntagRows: %d\ntagSize: %.9g\n"
                          "tagSpacing: %.9g\n",
                          b->grid_cols, b->grid_rows, b->grid_tag_size, b->grid_spacing);
  }
  n += (size_t)snprintf(buf + n, cap - n, "tagFamily: %s\nborderBits: %d\n", b->family, b->border_bits);
  if (b->grid_cols > 0) {
    n += (size_t)snprintf(buf + n, cap - n, "firstId: %d\n", b->grid_first_id);
  } else {
    n += (size_t)snprintf(buf + n, cap - n, "tags:\n");
    for (int i = 0; i < b->n_tags && n < cap; i++) {
      const ar_board_tag *t = &b->tags[i];
      n += (size_t)snprintf(buf + n, cap - n,
                            "  - {id: %d, center: [%.9g, %.9g], size: %.9g, rotation: %.9g}\n", t->id,
                            t->center[0], t->center[1], t->size, t->rotation * 180 / M_PI);
    }
  }
  if (n >= cap) {
    free(buf);
    return AR_ERANGE;
  }
  *text = buf;
  return AR_OK;
}
