/* The fuzz targets' scratch files. */
#include "fuzz_common.h"

#include "arcore.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static void quiet(enum ar_log_level level, const char *message, void *user) {
  (void)level, (void)message, (void)user;
}

const char *fuzz_dir(void) {
  static char dir[256];
  if (!dir[0]) {
    snprintf(dir, sizeof dir, "%s/arlux-fuzz-XXXXXX", access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp");
    if (!mkdtemp(dir)) abort();
    /* every message formatted (its format bugs found too), none printed: they would flood the output */
    ar_log_set_level(AR_LOG_DEBUG);
    ar_log_set_hook(quiet, NULL);
  }
  return dir;
}

const char *fuzz_file(const char *name, const uint8_t *data, size_t size) {
  static char path[512];
  snprintf(path, sizeof path, "%s/%s", fuzz_dir(), name);
  FILE *f = fopen(path, "wb");
  if (!f) abort();
  if (size && fwrite(data, 1, size, f) != size) abort();
  fclose(f);
  return path;
}

static void put(const char *rel, const char *text) {
  fuzz_file(rel, (const uint8_t *)text, strlen(text));
}

const char *fuzz_session(void) {
  static char dir[300];
  if (dir[0]) return dir;
  snprintf(dir, sizeof dir, "%s/s", fuzz_dir());
  mkdir(dir, 0755);
  char sub[320];
  snprintf(sub, sizeof sub, "%s/scene", dir);
  mkdir(sub, 0755);
  put("s/session.json", "{\"format\": \"arlux-session\", \"version\": \"1.0\", \"producer\": \"fuzz\", \"created_t_ns\": 0,"
                        " \"streams\": [{\"name\": \"scene\", \"device\": \"fuzz\", \"width\": 8, \"height\": 8,"
                        " \"pixel_format\": \"MJPG\", \"fps\": 30, \"index\": \"scene/frames.csv\"}]}");
  put("s/scene/000000.jpg", "not a jpeg");
  put("s/scene/frames.csv", "#timestamp [ns],filename,sequence,driver_timestamp [ns],exposure_requested [us],"
                            "exposure [us],gain,bracket_id,bracket_index,flags,bytes,crc32\n");
  put("s/events.csv", "#timestamp [ns],stream,event,detail\n");
  put("s/CLOSED", "");
  return dir;
}
