/* arlux board: a board file drawn for printing at true scale. */
#include "cli.h"

#include "arcapture.h"
#include "artracking.h"

#include <cJSON.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const ar_command ar_cmd_board = {
    "board", "draw a board file for printing (PDF, SVG or PNG at true scale)",
    "usage: arlux board [--board FILE] --out OUT.pdf|OUT.svg|OUT.png [--save-board FILE.yaml] [--dpi N]\n"
    "                   [--paper NAME] [--json]\n\n"
    "Draws every tag of the board at its true size, centred on the page, with a scale bar (100 mm),\n"
    "each tag's id left of its lower edge, the board frame's origin with its x and y axes, and the\n"
    "board's parameters below, so a printout can be checked with a ruler. Print at 100 %, without\n"
    "fitting to the page. PDF, SVG and PNG carry the same page.\n"
    "A board file (YAML; docs/tracking.md) is a Kalibr AprilGrid:\n"
    "  target_type: aprilgrid, tagCols: 6, tagRows: 5, tagSize: 0.03 (m, the black square),\n"
    "  tagSpacing: 0.3 (the gap over tagSize), optional tagFamily (tag36h11), borderBits (1), firstId (0)\n"
    "or a list of tags: tags: [{id: 3, size: 0.05, center: [x, y], rotation: DEG}, ...] (with tagFamily).\n"
    "  --paper NAME  a4 (default), a3, a2, a1, a0, letter, legal, tabloid, or fit (a page of the\n"
    "                board's size); landscape when the board fits only so\n"
    "  --board FILE  the board file (docs/tracking.md); default: arlux's board, 6 x 5 tag36h11 tags of\n"
    "                30 mm, 9 mm apart, ids 0..29 (the bundled and synthetic sessions' board)\n"
    "  --save-board FILE.yaml  also write the board's file: what `calib intrinsics`, `record` and `run`\n"
    "                read (e.g. calib/board.yaml)\n"
    "  --dpi N       PNG resolution (default 300)\n",
    cmd_board};

typedef struct board_args {
  const char *board, *out, *save;
  ar_print_desc print;
  bool json;
} board_args;

static int parse(int argc, char **argv, board_args *a) {
  *a = (board_args){.print = {.paper = "a4"}};
  for (int i = 1; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(&ar_cmd_board, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    long v;
    if (strcmp(s, "--json") == 0) {
      a->json = true;
      continue;
    }
    if (i + 1 >= argc) return ar_cli_usage_error("board", "option '%s' needs a value", s);
    if (strcmp(s, "--board") == 0) a->board = argv[++i];
    else if (strcmp(s, "--out") == 0) a->out = argv[++i];
    else if (strcmp(s, "--save-board") == 0) a->save = argv[++i];
    else if (strcmp(s, "--paper") == 0) {
      a->print.paper = argv[++i];
      if (!ar_print_paper_known(a->print.paper))
        return ar_cli_usage_error("board", "--paper '%s' is none of a4, a3, a2, a1, a0, letter, legal, tabloid, fit", a->print.paper);
    } else if (strcmp(s, "--dpi") == 0) {
      if (!ar_cli_parse_int(argv[++i], 50, 2400, &v)) return ar_cli_usage_error("board", "--dpi '%s' is not in 50..2400", argv[i]);
      a->print.dpi = (int)v;
    } else return ar_cli_usage_error("board", "unknown argument '%s'", s);
  }
  if (!a->out) return ar_cli_usage_error("board", "--out FILE is required (.pdf, .svg or .png)");
  const char *dot = strrchr(a->out, '.');
  if (!dot || (strcmp(dot, ".pdf") && strcmp(dot, ".svg") && strcmp(dot, ".png")))
    return ar_cli_usage_error("board", "--out '%s' must end in .pdf, .svg or .png", a->out);
  return -1;
}

/* The board file given, else arlux's own board. */
static int load_board(const board_args *a, ar_board *b) {
  if (!a->board) return ar_board_make_grid(b, "tag36h11", 1, 6, 5, 0.03, 0.3, 0) ? ar_cli_fail("board", "the default board cannot be made") : -1;
  return ar_board_load(a->board, b) ? ar_cli_fail("board", "%s: not a usable board file", a->board) : -1;
}

static int draw(const board_args *a, const ar_board *b, ar_print_desc *d) {
  const char *dot = strrchr(a->out, '.');
  int rc;
  if (strcmp(dot, ".png") == 0) {
    ar_image img;
    uint8_t *png = NULL;
    size_t size = 0;
    rc = ar_board_raster(b, d, &img);
    if (!rc) rc = ar_png_encode(&img, &png, &size);
    if (!rc) rc = ar_file_write_atomic(a->out, png, size);
    free(png);
    ar_image_free(&img);
  } else {
    d->format = strcmp(dot, ".svg") == 0 ? AR_PRINT_SVG : AR_PRINT_PDF;
    rc = ar_board_print(b, d, a->out);
  }
  return rc ? ar_cli_fail("board", "%s: could not be drawn: %s", a->out, ar_strerror(rc)) : -1;
}

static int save_board(const board_args *a, const ar_board *b) {
  char *yaml = NULL;
  int rc = ar_board_to_yaml(b, &yaml);
  if (!rc) rc = ar_file_write_atomic(a->save, yaml, strlen(yaml));
  free(yaml);
  return rc ? ar_cli_fail("board", "--save-board %s: not written: %s", a->save, ar_strerror(rc)) : -1;
}

static void report(const board_args *a, const ar_board *b, const ar_print_desc *d) {
  double w = 0, h = 0;
  ar_board_page(b, d, &w, &h);
  double size_mm = b->tags[0].size * 1000;
  if (a->json) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "out", a->out);
    cJSON_AddStringToObject(o, "paper", d->paper);
    double page[2] = {w, h};
    cJSON_AddItemToObject(o, "page_mm", cJSON_CreateDoubleArray(page, 2));
    cJSON_AddNumberToObject(o, "tags", b->n_tags);
    cJSON_AddNumberToObject(o, "tag_size_mm", size_mm);
    if (a->save) cJSON_AddStringToObject(o, "board_file", a->save);
    ar_cli_print_json(o);
  } else if (!ar_cli_quiet) {
    fprintf(stderr, "board: %s written: %d tags of %.1f mm on a %.0f x %.0f mm page (%s%s); print at 100 %%\n", a->out,
            b->n_tags, size_mm, w, h, d->paper, w > h ? ", landscape" : "");
    if (a->save) fprintf(stderr, "board: %s written: the board's file\n", a->save);
  }
}

int cmd_board(int argc, char **argv) {
  board_args a;
  int status = parse(argc, argv, &a);
  if (status >= 0) return status;
  ar_board *b = malloc(sizeof *b);
  if (!b) return ar_cli_fail("board", "out of memory");
  status = load_board(&a, b);
  if (status < 0) status = draw(&a, b, &a.print);
  if (status < 0 && a.save) status = save_board(&a, b);
  if (status < 0) report(&a, b, &a.print), status = EXIT_OK;
  free(b);
  return status;
}
