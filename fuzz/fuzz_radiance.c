/* Radiance .hdr files (flat and run-length encoded scanlines). */
#include "arcapture.h"
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  ar_image img = {0};
  if (ar_hdr_read(fuzz_file("image.hdr", data, size), &img) == AR_OK) ar_image_free(&img);
  return 0;
}
