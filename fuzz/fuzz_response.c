/* Camera response curves (CSV: value, r, g, b). */
#include "arcapture.h"
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  ar_response r;
  ar_response_load(fuzz_file("response.csv", data, size), &r);
  return 0;
}
