/* Camera files: OpenCV FileStorage YAML, ROS camera_info, Kalibr camchain (detected by content). */
#include "arcalib.h"
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  ar_camera cam;
  ar_calib_read(fuzz_file("camera.yaml", data, size), &cam, NULL);
  return 0;
}
