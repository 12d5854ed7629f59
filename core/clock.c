/* The monotonic clock every timestamp of arlux is on. */
#include "arcore.h"

#include <time.h>

int64_t ar_now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}
