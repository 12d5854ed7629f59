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
    "usage: arlux board --board FILE --out OUT.pdf|OUT.svg|OUT.png [--dpi N] [--paper NAME] [--json]\n\n"
    "Draws every tag of the board at its true size, centred on the page, with a scale bar (100 mm),\n"
    "each tag's id under it, the board frame's origin with its x and y axes, and the board's\n"
    "parameters in the margin (PDF, SVG) so a printout can be checked with a ruler. Print at 100 %,\n"
    "without fitting to the page. PNG carries the scale bar and the axes but no text.\n"
    "  --paper NAME  a4 (default), a3, a2, a1, a0, letter, legal, tabloid, or fit (a page of the\n"
    "                board's size); landscape when the board fits only so\n"
    "  --dpi N       PNG resolution (default 300)\n",
    cmd_board};

int cmd_board(int argc, char **argv) {
  const char *board_path = NULL, *out = NULL;
  ar_print_desc d = {.paper = "a4"};
  bool json = false;
  for (int i = 1; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(&ar_cmd_board, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    long v;
    if (strcmp(s, "--json") == 0) {
      json = true;
      continue;
    }
    if (i + 1 >= argc) return ar_cli_usage_error("board", "option '%s' needs a value", s);
    if (strcmp(s, "--board") == 0) board_path = argv[++i];
    else if (strcmp(s, "--out") == 0) out = argv[++i];
    else if (strcmp(s, "--paper") == 0) {
      d.paper = argv[++i];
      if (!ar_print_paper_known(d.paper))
        return ar_cli_usage_error("board", "--paper '%s' is none of a4, a3, a2, a1, a0, letter, legal, tabloid, fit", d.paper);
    } else if (strcmp(s, "--dpi") == 0) {
      if (!ar_cli_parse_int(argv[++i], 50, 2400, &v)) return ar_cli_usage_error("board", "--dpi '%s' is not in 50..2400", argv[i]);
      d.dpi = (int)v;
    } else return ar_cli_usage_error("board", "unknown argument '%s'", s);
  }
  if (!board_path || !out) return ar_cli_usage_error("board", "--board FILE and --out FILE are required");
  const char *dot = strrchr(out, '.');
  if (!dot || (strcmp(dot, ".pdf") && strcmp(dot, ".svg") && strcmp(dot, ".png")))
    return ar_cli_usage_error("board", "--out '%s' must end in .pdf, .svg or .png", out);
  ar_board *b = malloc(sizeof *b);
  if (!b) return ar_cli_fail("board", "out of memory");
  if (ar_board_load(board_path, b)) {
    free(b);
    return ar_cli_fail("board", "%s: not a usable board file", board_path);
  }
  int rc;
  if (strcmp(dot, ".png") == 0) {
    ar_image img;
    uint8_t *png = NULL;
    size_t size = 0;
    rc = ar_board_raster(b, &d, &img);
    if (!rc) rc = ar_png_encode(&img, &png, &size);
    if (!rc) rc = ar_file_write_atomic(out, png, size);
    free(png);
    ar_image_free(&img);
  } else {
    d.format = strcmp(dot, ".svg") == 0 ? AR_PRINT_SVG : AR_PRINT_PDF;
    rc = ar_board_print(b, &d, out);
  }
  double w = 0, h = 0;
  if (!rc) ar_board_page(b, &d, &w, &h);
  int tags = b->n_tags;
  double size_mm = b->tags[0].size * 1000;
  free(b);
  if (rc) return ar_cli_fail("board", "%s: could not be drawn: %s", out, ar_strerror(rc));
  if (json) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "out", out);
    cJSON_AddStringToObject(o, "paper", d.paper);
    double page[2] = {w, h};
    cJSON_AddItemToObject(o, "page_mm", cJSON_CreateDoubleArray(page, 2));
    cJSON_AddNumberToObject(o, "tags", tags);
    cJSON_AddNumberToObject(o, "tag_size_mm", size_mm);
    ar_cli_print_json(o);
  } else if (!ar_cli_quiet)
    fprintf(stderr, "board: %s written: %d tags of %.1f mm on a %.0f x %.0f mm page (%s%s); print at 100 %%\n", out, tags,
            size_mm, w, h, d.paper, w > h ? ", landscape" : "");
  return EXIT_OK;
}
