/* Poses per frame from a CSV file (ar_pose_file_read): the synthetic truth's scene_poses.csv, or an
 * external tracker's output in the same columns. */
#include "arcore.h"

#include <stdlib.h>
#include <string.h>

#define POSE_FILE_MAX_BYTES (64u << 20)

/* One row's 14 comma-separated numbers; false when the line holds anything else. */
static bool parse_row(char *line, ar_pose_row *row) {
  double v[14];
  int k = 0;
  for (char *p = line, *end; k < 14; p = end + (*end == ',')) {
    v[k] = strtod(p, &end);
    if (end == p) break;
    k++;
    if (*end != ',') break;
  }
  if (k != 14 || !(v[1] >= 0 && v[1] < 1.8e19)) return false;
  row->t_ns = v[0], row->sequence = (uint64_t)v[1];
  memcpy(row->T.R, &v[2], sizeof row->T.R), memcpy(row->T.t, &v[11], sizeof row->T.t);
  return true;
}

static int by_sequence(const void *a, const void *b) {
  uint64_t x = ((const ar_pose_row *)a)->sequence, y = ((const ar_pose_row *)b)->sequence;
  return (x > y) - (x < y);
}

int ar_pose_file_read(const char *path, ar_pose_file *out) {
  memset(out, 0, sizeof *out);
  uint8_t *text;
  size_t size;
  int rc = ar_input_read(path, POSE_FILE_MAX_BYTES, &text, &size);
  if (rc) {
    ar_log(AR_LOG_ERROR, "%s: the poses cannot be read (%s)", path, ar_strerror(rc));
    return rc;
  }
  size_t lines = 1;
  for (size_t i = 0; i < size; i++) lines += text[i] == '\n';
  out->rows = malloc(sizeof *out->rows * lines);
  if (!out->rows) rc = AR_ENOMEM;
  char *save = NULL, *line = rc ? NULL : strtok_r((char *)text, "\n", &save);
  for (int number = 1; line; line = strtok_r(NULL, "\n", &save), number++) {
    if (line[0] == '#' || line[0] == '\r' || line[0] == 0) continue;
    if (!parse_row(line, &out->rows[out->n])) {
      ar_log(AR_LOG_ERROR, "%s:%d: not a pose row (timestamp, sequence, r00..r22, tx, ty, tz: 14 numbers)", path, number);
      rc = AR_EFORMAT;
      break;
    }
    out->n++;
  }
  free(text);
  if (rc) ar_pose_file_free(out);
  else qsort(out->rows, (size_t)out->n, sizeof *out->rows, by_sequence);
  return rc;
}

void ar_pose_file_free(ar_pose_file *f) {
  free(f->rows);
  memset(f, 0, sizeof *f);
}

const ar_pose *ar_pose_file_find(const ar_pose_file *f, uint64_t sequence) {
  ar_pose_row key = {.sequence = sequence};
  const ar_pose_row *r = f->n ? bsearch(&key, f->rows, (size_t)f->n, sizeof *f->rows, by_sequence) : NULL;
  return r ? &r->T : NULL;
}
