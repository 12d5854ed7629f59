/* A stream's index (frames.csv): every line read, sizes and CRCs checked, the frames loaded. */
#include "arcapture.h"
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  const char *dir = fuzz_session();
  fuzz_file("s/scene/frames.csv", data, size);
  ar_session s;
  if (ar_session_open(dir, &s) != AR_OK) return 0;
  ar_frame_reader *r;
  if (ar_frame_reader_open(&r, &s, 0) == AR_OK) {
    ar_recorded_frame f;
    for (int i = 0; i < 100000 && ar_frame_reader_next(r, &f) != AR_EOF; i++) {
    }
    ar_frame_reader_close(r);
  }
  ar_problem_list problems = {0};
  ar_session_check(dir, &problems);
  ar_problem_list_free(&problems);
  return 0;
}
