/* Printable boards: the tags' black cells as rectangles in millimetres, drawn as PDF, SVG or PNG at
 * true scale, with a scale bar and the board's parameters. */
#include "artracking.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct rect {
  double x, y, w, h; /* mm, origin top-left of the paper, y down */
} rect;

typedef struct label {
  double x, y, size; /* mm: the text's baseline, where it starts (or ends, right_aligned), its height */
  bool right_aligned;
  char text[256];
} label;

typedef struct layout {
  double paper_w, paper_h;
  int n;
  rect *cells; /* black cells, plus the scale bar's marks and the origin's axes */
  double bar_x, bar_y, bar_len;
  int n_labels;
  label *labels; /* each tag's id, the origin's "x", "y", "origin", the bar's length, the caption */
} layout;

static void add(layout *l, double x, double y, double w, double h) { l->cells[l->n++] = (rect){x, y, w, h}; }

static void add_label(layout *l, double x, double y, double size, bool right_aligned, const char *text) {
  label *t = &l->labels[l->n_labels++];
  *t = (label){x, y, size, right_aligned, ""};
  snprintf(t->text, sizeof t->text, "%s", text);
}

static void free_layout(layout *l) {
  free(l->cells);
  free(l->labels);
}

/* Paper sizes, mm (portrait); "fit": a page of the board's size with its margins. */
static const struct { const char *name; double w, h; } papers[] = {
    {"a4", 210, 297},     {"a3", 297, 420},         {"a2", 420, 594},        {"a1", 594, 841}, {"a0", 841, 1189},
    {"letter", 215.9, 279.4}, {"legal", 215.9, 355.6}, {"tabloid", 279.4, 431.8}, {"fit", 0, 0}};

bool ar_print_paper_known(const char *name) {
  for (size_t i = 0; i < sizeof papers / sizeof papers[0]; i++)
    if (strcmp(name, papers[i].name) == 0) return true;
  return false;
}

/* The page around the board (mm): what printers cannot print on each edge; left and right of the
 * board the ids of its first column and the origin's axes with their label; below it the x axis, then
 * the scale bar (ticks 4 mm, the bar 0.5 mm) and the caption (one line). */
#define EDGE_MM 5
#define SIDE_MM 18
#define AXIS_MM 5
#define BAR_MM 4.5
#define CAPTION_MM 4.2
#define BELOW_MM (AXIS_MM + BAR_MM + CAPTION_MM + EDGE_MM)

/* The paper, turned landscape when the board fits only so; false when it does not fit at all. */
static bool choose_paper(const char *name, double bw, double bh, double *pw, double *ph) {
  size_t i = 0;
  while (i + 1 < sizeof papers / sizeof papers[0] && strcmp(name, papers[i].name)) i++;
  double need_w = bw + 2 * (SIDE_MM + EDGE_MM), need_h = bh + EDGE_MM + BELOW_MM;
  if (strcmp(papers[i].name, "fit") == 0) {
    *pw = fmax(need_w, 200), *ph = need_h; /* 200: the bar and the caption's line */
    return true;
  }
  *pw = papers[i].w, *ph = papers[i].h;
  if (need_w <= *pw && need_h <= *ph) return true;
  if (need_w <= *ph && need_h <= *pw) {
    double t = *pw;
    *pw = *ph, *ph = t;
    return true;
  }
  return false;
}

/* The smallest standard paper the board fits on, for the message when it does not fit. */
static const char *smallest_paper(double bw, double bh) {
  static const char *const order[] = {"a4", "letter", "legal", "a3", "tabloid", "a2", "a1", "a0"};
  double w, h;
  for (size_t i = 0; i < sizeof order / sizeof order[0]; i++)
    if (choose_paper(order[i], bw, bh, &w, &h)) return order[i];
  return "fit";
}

/* The board's cells and scale bar on the page; the board frame's +y is the page's up. */
static int make_layout(const ar_board *b, const ar_print_desc *d, layout *l) {
  memset(l, 0, sizeof *l);
  const char *paper = d->paper ? d->paper : "a4";
  if (!ar_print_paper_known(paper)) return AR_EINVAL;
  double bounds[4];
  ar_board_bounds(b, bounds);
  double bw = (bounds[2] - bounds[0]) * 1000, bh = (bounds[3] - bounds[1]) * 1000;
  if (!(bw > 0 && bh > 0 && bw < 1e5 && bh < 1e5)) {
    ar_log(AR_LOG_ERROR, "board %g x %g mm: not a size to print", bw, bh);
    return AR_ERANGE;
  }
  if (!choose_paper(paper, bw, bh, &l->paper_w, &l->paper_h)) {
    ar_log(AR_LOG_ERROR, "board %.0f x %.0f mm does not fit on %s paper with its margins: --paper %s (or fit) does", bw, bh,
           paper, smallest_paper(bw, bh));
    return AR_ERANGE;
  }
  size_t cap = 64;
  for (int i = 0; i < b->n_tags; i++) cap += 256;
  l->cells = malloc(cap * sizeof *l->cells);
  l->labels = malloc(((size_t)b->n_tags + 8) * sizeof *l->labels);
  if (!l->cells || !l->labels) {
    free_layout(l);
    return AR_ENOMEM;
  }
  /* centred across, and down in the room the edge and what goes below leave */
  double ox = (l->paper_w - bw) / 2, oy = EDGE_MM + (l->paper_h - EDGE_MM - BELOW_MM - bh) / 2;
  /* the gap between neighbouring tags' black squares: a grid's spacing, else two cells */
  for (int i = 0; i < b->n_tags; i++) {
    ar_tag_pattern p;
    int rc = ar_tag_pattern_get(b->family, b->border_bits, b->tags[i].id, &p);
    if (rc) {
      free_layout(l);
      return rc;
    }
    if (b->tags[i].rotation != 0) {
      ar_log(AR_LOG_ERROR, "printing rotated tags is not supported (tag %d)", b->tags[i].id);
      free_layout(l);
      return AR_EINVAL;
    }
    double cell = b->tags[i].size * 1000 / p.width_at_border, half = cell * p.total_width / 2;
    double black = cell * p.width_at_border / 2, gap = b->grid_cols > 0 ? b->grid_spacing * b->tags[i].size * 1000 : 2 * cell;
    double cx = ox + (b->tags[i].center[0] - bounds[0]) * 1000, cy = oy + (bounds[3] - b->tags[i].center[1]) * 1000;
    for (int r = 0; r < p.total_width; r++)
      for (int c = 0; c < p.total_width; c++)
        if (p.black[r][c]) add(l, cx - half + c * cell, cy - half + r * cell, cell, cell);
    /* its id left of its black square, level with its bottom edge: an eighth of the gap from its own
     * tag, the rest of the gap to the next one */
    char id[16];
    snprintf(id, sizeof id, "%d", b->tags[i].id);
    add_label(l, cx - black - 0.12 * gap, cy + black, fmin(3, 0.3 * gap), true, id);
  }
  /* the board frame's origin and axes (x right, y up on the page), 15 mm each, drawn 2.5 mm below and
   * 6 mm left of it, clear of the tags and of the first column's ids */
  double x0 = ox + (0 - bounds[0]) * 1000 - 6, y0 = oy + (bounds[3] - 0) * 1000 + 2.5;
  add(l, x0, y0 - 0.2, 15, 0.4), add(l, x0 - 0.2, y0 - 15, 0.4, 15);
  add(l, x0 + 13, y0 - 1, 2, 2), add(l, x0 - 1, y0 - 15, 2, 2); /* the axes' ends */
  add_label(l, x0 + 16, y0 + 1, 3, false, "x"), add_label(l, x0 - 1.5, y0 - 16, 3, true, "y");
  add_label(l, x0 - 2, y0 + 1, 2.5, true, "origin");
  /* the scale bar (10 mm ticks, longer every 50) and its length, then the caption */
  l->bar_len = l->paper_w - 2 * EDGE_MM >= 130 ? 100 : 50;
  l->bar_x = EDGE_MM + 3, l->bar_y = oy + bh + AXIS_MM + 4;
  add(l, l->bar_x, l->bar_y, l->bar_len, 0.5);
  for (int k = 0; k <= l->bar_len / 10; k++) add(l, l->bar_x + 10 * k - 0.25, l->bar_y - (k % 5 ? 2 : 4), 0.5, k % 5 ? 2 : 4);
  char text[256];
  snprintf(text, sizeof text, "%.0f mm", l->bar_len);
  add_label(l, l->bar_x + l->bar_len + 2, l->bar_y + 0.5, 3, false, text);
  if (b->grid_cols > 0)
    snprintf(text, sizeof text, "%s AprilGrid %dx%d, tags %.2f mm, spacing %.3g (%.2f mm), ids from %d, border %d bit%s. "
             "Print at 100 %% (no scaling): the bar is %.0f mm.", b->family, b->grid_cols, b->grid_rows,
             b->grid_tag_size * 1000, b->grid_spacing, b->grid_spacing * b->grid_tag_size * 1000, b->grid_first_id,
             b->border_bits, b->border_bits > 1 ? "s" : "", l->bar_len);
  else
    snprintf(text, sizeof text, "%s, %d tags of %.2f mm, border %d bit%s. Print at 100 %% (no scaling): the bar is %.0f mm.",
             b->family, b->n_tags, b->tags[0].size * 1000, b->border_bits, b->border_bits > 1 ? "s" : "", l->bar_len);
  add_label(l, l->bar_x, l->bar_y + 0.5 + CAPTION_MM, 2.6, false, text);
  return AR_OK;
}

/* Helvetica's advance widths (its AFM, in em) of the characters the page's labels hold; 0.6 else. */
static double helvetica_width(const char *text) {
  static const double lower[26] = {0.556, 0.556, 0.5,   0.556, 0.556, 0.278, 0.556, 0.556, 0.222, 0.222, 0.5,   0.222, 0.833,
                                   0.556, 0.556, 0.556, 0.556, 0.333, 0.5,   0.278, 0.556, 0.5,   0.722, 0.5,   0.5,   0.5};
  double w = 0;
  for (const char *c = text; *c; c++)
    w += *c >= '0' && *c <= '9' ? 0.556 : *c >= 'a' && *c <= 'z' ? lower[*c - 'a'] : *c == ' ' ? 0.278 : 0.6;
  return w;
}

/* Where a label's text starts (mm): its x, or its x less its width when it ends there. */
static double label_start(const label *t) { return t->right_aligned ? t->x - helvetica_width(t->text) * t->size : t->x; }

static int write_svg(const layout *l, FILE *f) {
  fprintf(f, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%gmm\" height=\"%gmm\" "
             "viewBox=\"0 0 %g %g\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n<g fill=\"black\">\n",
          l->paper_w, l->paper_h, l->paper_w, l->paper_h);
  for (int i = 0; i < l->n; i++)
    fprintf(f, "<rect x=\"%.4f\" y=\"%.4f\" width=\"%.4f\" height=\"%.4f\"/>\n", l->cells[i].x, l->cells[i].y, l->cells[i].w, l->cells[i].h);
  fprintf(f, "</g>\n");
  for (int k = 0; k < l->n_labels; k++)
    fprintf(f, "<text x=\"%.3f\" y=\"%.3f\" font-family=\"Helvetica, Arial, sans-serif\" font-size=\"%.2f\"%s>%s</text>\n",
            l->labels[k].x, l->labels[k].y, l->labels[k].size, l->labels[k].right_aligned ? " text-anchor=\"end\"" : "",
            l->labels[k].text);
  fprintf(f, "</svg>\n");
  return ferror(f) ? AR_EIO : AR_OK;
}

/* A one-page PDF 1.4: black rectangles ("re f") and Helvetica text, in points (72 per inch). */
static int write_pdf(const layout *l, FILE *f) {
  const double pt = 72 / 25.4;
  size_t len = 64 + (size_t)l->n * 64 + (size_t)l->n_labels * 360 + 1024;
  char *content = malloc(len);
  if (!content) return AR_ENOMEM;
  size_t c = 0;
  c += (size_t)snprintf(content + c, len - c, "0 g\n");
  for (int i = 0; i < l->n; i++) /* PDF's y is up from the bottom */
    c += (size_t)snprintf(content + c, len - c, "%.3f %.3f %.3f %.3f re f\n", l->cells[i].x * pt,
                          (l->paper_h - l->cells[i].y - l->cells[i].h) * pt, l->cells[i].w * pt, l->cells[i].h * pt);
  for (int k = 0; k < l->n_labels; k++)
    c += (size_t)snprintf(content + c, len - c, "BT /F1 %.2f Tf %.2f %.2f Td (%s) Tj ET\n", l->labels[k].size * pt,
                          label_start(&l->labels[k]) * pt, (l->paper_h - l->labels[k].y) * pt, l->labels[k].text);
  long off[6];
  fprintf(f, "%%PDF-1.4\n");
  off[1] = ftell(f);
  fprintf(f, "1 0 obj << /Type /Catalog /Pages 2 0 R >> endobj\n");
  off[2] = ftell(f);
  fprintf(f, "2 0 obj << /Type /Pages /Kids [3 0 R] /Count 1 >> endobj\n");
  off[3] = ftell(f);
  fprintf(f, "3 0 obj << /Type /Page /Parent 2 0 R /MediaBox [0 0 %.3f %.3f] /Contents 4 0 R "
             "/Resources << /Font << /F1 5 0 R >> >> >> endobj\n", l->paper_w * pt, l->paper_h * pt);
  off[4] = ftell(f);
  fprintf(f, "4 0 obj << /Length %zu >> stream\n%s\nendstream endobj\n", c + 1, content);
  off[5] = ftell(f);
  fprintf(f, "5 0 obj << /Type /Font /Subtype /Type1 /BaseFont /Helvetica >> endobj\n");
  long xref = ftell(f);
  fprintf(f, "xref\n0 6\n0000000000 65535 f \n");
  for (int i = 1; i <= 5; i++) fprintf(f, "%010ld 00000 n \n", off[i]);
  fprintf(f, "trailer << /Size 6 /Root 1 0 R >>\nstartxref\n%ld\n%%%%EOF\n", xref);
  free(content);
  return ferror(f) ? AR_EIO : AR_OK;
}

/* A raster at the given dpi: cell edges at the nearest pixel boundary; the labels in OpenCV's
 * Hershey font at Helvetica's cap height (0.72 of the size). */
static int rasterize(const layout *l, int dpi, ar_image *img) {
  double px = dpi / 25.4;
  int rc = ar_image_alloc(img, AR_PIX_GRAY8, (int)lrint(l->paper_w * px), (int)lrint(l->paper_h * px));
  if (rc) return rc;
  memset(img->data, 255, img->stride * (size_t)img->height);
  for (int i = 0; i < l->n; i++) {
    int x0 = (int)lrint(l->cells[i].x * px), x1 = (int)lrint((l->cells[i].x + l->cells[i].w) * px);
    int y0 = (int)lrint(l->cells[i].y * px), y1 = (int)lrint((l->cells[i].y + l->cells[i].h) * px);
    x1 = x1 > x0 ? x1 : x0 + 1, y1 = y1 > y0 ? y1 : y0 + 1;
    x0 = x0 < 0 ? 0 : x0, y0 = y0 < 0 ? 0 : y0;
    x1 = x1 > img->width ? img->width : x1, y1 = y1 > img->height ? img->height : y1;
    for (int y = y0; y < y1; y++) memset(ar_image_at(img, x0, y), 0, (size_t)(x1 - x0));
  }
  for (int k = 0; k < l->n_labels && !rc; k++) {
    const label *t = &l->labels[k];
    double at[2] = {t->x * px, t->y * px};
    rc = ar_cv_draw_page_text(img, at, t->text, 0.72 * t->size * px, t->right_aligned, 0);
  }
  if (rc) ar_image_free(img);
  return rc;
}

int ar_board_raster(const ar_board *b, const ar_print_desc *d, ar_image *gray) {
  memset(gray, 0, sizeof *gray);
  if (!b || !d || b->n_tags < 1) return AR_EINVAL;
  layout l;
  int rc = make_layout(b, d, &l);
  if (rc) return rc;
  rc = rasterize(&l, d->dpi > 0 ? d->dpi : 300, gray);
  free_layout(&l);
  return rc;
}

int ar_board_page(const ar_board *b, const ar_print_desc *d, double *width_mm, double *height_mm) {
  if (!b || !d || b->n_tags < 1) return AR_EINVAL;
  layout l;
  int rc = make_layout(b, d, &l);
  if (rc) return rc;
  *width_mm = l.paper_w, *height_mm = l.paper_h;
  free_layout(&l);
  return AR_OK;
}

int ar_board_print(const ar_board *b, const ar_print_desc *d, const char *path) {
  if (!b || !d || !path || b->n_tags < 1 || d->format == AR_PRINT_PNG) return AR_EINVAL;
  layout l;
  int rc = make_layout(b, d, &l);
  if (rc) return rc;
  char tmp[1100];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  FILE *f = fopen(tmp, "wb");
  if (!f) rc = AR_EIO;
  else {
    rc = d->format == AR_PRINT_SVG ? write_svg(&l, f) : write_pdf(&l, f);
    if (fclose(f) != 0 && !rc) rc = AR_EIO;
  }
  free_layout(&l);
  if (!rc && rename(tmp, path) != 0) rc = AR_EIO;
  if (rc) remove(tmp);
  return rc;
}
