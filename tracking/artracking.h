/* artracking: AprilTag boards (layouts, tag patterns, board files). Detection, PnP and the
 * temporal filter come with the tracking issue. */
#ifndef ARTRACKING_H
#define ARTRACKING_H

#include "arcore.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AR_BOARD_MAX_TAGS 1024

typedef struct ar_board_tag {
  int id;
  double center[2]; /* board frame, metres */
  double size;      /* side of the black square, metres */
  double rotation;  /* about z, radians */
} ar_board_tag;

/* A board: a set of tags of one family on a plane, board frame z up out of the print. */
typedef struct ar_board {
  char family[32]; /* "tag36h11" */
  int border_bits; /* 1 for standard AprilTags, 2 for Kalibr AprilGrids */
  int n_tags;
  ar_board_tag tags[AR_BOARD_MAX_TAGS];
  /* When built from an AprilGrid: its parameters (cols 0 otherwise). */
  int grid_cols, grid_rows, grid_first_id;
  double grid_tag_size, grid_spacing; /* metres; spacing as a fraction of the tag size */
} ar_board;

/* A Kalibr AprilGrid: tag (col c, row r) has id first_id + r * cols + c, its black square's
 * lower-left corner at (c, r) * size * (1 + spacing). */
int ar_board_make_grid(ar_board *board, const char *family, int border_bits, int cols, int rows,
                       double tag_size, double spacing, int first_id);
/* The 4 corners of tag i's black square in the board frame, counter-clockwise seen from +z,
 * starting at its lower left (x, y, 0), as AprilTag reports them (p[0..3]). */
void ar_board_tag_corners(const ar_board *board, int i, double corners[4][3]);
/* Axis-aligned bounds of all tags' black squares (metres): min x, min y, max x, max y. */
void ar_board_bounds(const ar_board *board, double bounds[4]);
/* Writes the board file (YAML, Kalibr AprilGrid keys plus tagFamily, borderBits, firstId).
 * *text is malloc'ed. */
int ar_board_to_yaml(const ar_board *board, char **text);

/* A tag's printed pattern: cells of side size / (width_at_border) on a total_width grid,
 * true = black. Row 0 is the top of the printed tag (largest board y). */
typedef struct ar_tag_pattern {
  int total_width;     /* cells across the pattern, white rim included */
  int width_at_border; /* cells across the black square */
  unsigned char black[16][16];
} ar_tag_pattern;

/* The pattern of a tag id of a family, from libapriltag's code book. */
int ar_tag_pattern_get(const char *family, int border_bits, int id, ar_tag_pattern *out);

#ifdef __cplusplus
}
#endif
#endif
