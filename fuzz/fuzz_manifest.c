/* session.json: the manifest reader, then the summary and the checker over what it names. */
#include "arcapture.h"
#include "fuzz_common.h"

#include <stdio.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  const char *dir = fuzz_session();
  char name[64];
  snprintf(name, sizeof name, "s/session.json");
  fuzz_file(name, data, size);
  ar_session s;
  if (ar_session_open(dir, &s) == AR_OK) {
    ar_session_summary sum;
    ar_session_summarize(dir, &sum);
  }
  ar_problem_list problems = {0};
  ar_session_check(dir, &problems);
  ar_problem_list_free(&problems);
  return 0;
}
