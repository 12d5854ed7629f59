/* Camera frames: MJPEG (TurboJPEG, stop on warning) and PNG (libspng), as RGB and as grey. */
#include "arcapture.h"
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  enum ar_pixel_format formats[2] = {AR_PIX_RGB8, AR_PIX_GRAY8};
  for (int i = 0; i < 2; i++) {
    ar_image img = {0};
    bool degraded;
    if (ar_image_decode(data, size, formats[i], &img, &degraded) == AR_OK) ar_image_free(&img);
  }
  return 0;
}
