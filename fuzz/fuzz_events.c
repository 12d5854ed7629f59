/* events.csv: the bracket reader, the checker and the summary. */
#include "arcapture.h"
#include "fuzz_common.h"

#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  const char *dir = fuzz_session();
  fuzz_file("s/events.csv", data, size);
  ar_bracket_frame *frames;
  int n;
  if (ar_session_bracket_frames(dir, "scene", &frames, &n) == AR_OK) free(frames);
  ar_problem_list problems = {0};
  ar_session_check(dir, &problems);
  ar_problem_list_free(&problems);
  ar_session_summary sum;
  ar_session_summarize(dir, &sum);
  return 0;
}
