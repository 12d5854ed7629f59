/* OpenEXR files through our reader (the C API behind its whitelist; DWA through OpenCV). */
#include "arcapture.h"
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  ar_image img = {0};
  if (ar_exr_read(fuzz_file("image.exr", data, size), &img) == AR_OK) ar_image_free(&img);
  return 0;
}
