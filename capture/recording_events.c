/* events.csv read back: the probe brackets the recorder completed ("bracket" events). */
#include "arcapture.h"
#include "recording_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Appends the SEQ@US pairs of one event's detail ("id N: SEQ@US SEQ@US ..."). */
static int add_pairs(const char *detail, ar_bracket_frame **list, int *n, int *cap) {
  const char *p = strchr(detail, ':');
  long long id = -1;
  if (!p || sscanf(detail, "id %lld", &id) != 1) return AR_OK;
  for (p++;;) {
    unsigned long long seq;
    long long us;
    int used;
    if (sscanf(p, " %llu@%lld%n", &seq, &us, &used) != 2) return AR_OK;
    p += used;
    if (*n == *cap) {
      int c = *cap ? 2 * *cap : 64;
      ar_bracket_frame *l = realloc(*list, sizeof *l * (size_t)c);
      if (!l) return AR_ENOMEM;
      *list = l, *cap = c;
    }
    (*list)[(*n)++] = (ar_bracket_frame){.bracket_id = id, .sequence = seq, .exposure_us = us};
  }
}

int ar_session_bracket_frames(const char *dir, const char *stream, ar_bracket_frame **out, int *count) {
  *out = NULL, *count = 0;
  char path[AR_PATH_MAX];
  if (ar_path_join(path, sizeof path, dir, "events.csv")) return AR_EINVAL;
  FILE *f;
  int open_rc = ar_input_open(path, AR_INPUT_TABLE_MAX_BYTES, &f);
  if (open_rc == AR_ENOENT) return AR_OK; /* no events: no brackets */
  if (open_rc) return open_rc;
  char line[1024];
  int cap = 0, rc = AR_OK;
  while (!rc && fgets(line, sizeof line, f)) {
    char *s1 = strchr(line, ','), *s2 = s1 ? strchr(s1 + 1, ',') : NULL, *s3 = s2 ? strchr(s2 + 1, ',') : NULL;
    if (line[0] == '#' || !s3) continue;
    size_t name_len = (size_t)(s2 - s1 - 1);
    bool ours = strlen(stream) == name_len && strncmp(s1 + 1, stream, name_len) == 0;
    if (ours && strncmp(s2 + 1, "bracket,", 8) == 0) rc = add_pairs(s3 + 1, out, count, &cap);
  }
  fclose(f);
  if (rc) free(*out), *out = NULL, *count = 0;
  return rc;
}
