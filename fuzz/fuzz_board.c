/* Board files: Kalibr AprilGrid keys or tag lists; a board that loads is laid out as YAML again. */
#include "artracking.h"
#include "fuzz_common.h"

#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  ar_board *b = malloc(sizeof *b);
  if (ar_board_load(fuzz_file("board.yaml", data, size), b) == AR_OK) {
    char *text;
    if (ar_board_to_yaml(b, &text) == AR_OK) free(text);
    double bounds[4];
    ar_board_bounds(b, bounds);
  }
  free(b);
  return 0;
}
