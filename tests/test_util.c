#define _GNU_SOURCE /* program_invocation_short_name */
#include "test_util.h"

#include <errno.h>
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

void tu_make_temp_dir(char *out, size_t size, const char *tag) {
  const char *base = getenv("TMPDIR");
  snprintf(out, size, "%s/arlux-%s-XXXXXX", base && *base ? base : "/tmp", tag);
  if (!mkdtemp(out)) fail_msg("cannot create a temporary directory %s", out);
}

char tu_scratch[512];

int tu_scratch_setup(void **state) {
  (void)state;
  tu_make_temp_dir(tu_scratch, sizeof tu_scratch, program_invocation_short_name);
  return 0;
}

int tu_scratch_teardown(void **state) {
  (void)state;
  tu_remove_tree(tu_scratch);
  return 0;
}

void tu_remove_tree(const char *path) {
  struct stat st;
  if (lstat(path, &st) != 0) return;
  if (S_ISDIR(st.st_mode)) {
    DIR *d = opendir(path);
    struct dirent *e;
    while (d && (e = readdir(d))) {
      if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
      char child[4096];
      snprintf(child, sizeof child, "%s/%s", path, e->d_name);
      tu_remove_tree(child);
    }
    if (d) closedir(d);
    rmdir(path);
  } else {
    unlink(path);
  }
}

uint8_t *tu_read_file(const char *path, size_t *size) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  uint8_t *buf = malloc((size_t)n + 1);
  if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
    free(buf);
    buf = NULL;
  }
  fclose(f);
  if (buf) buf[n] = 0, *size = (size_t)n;
  return buf;
}

bool tu_write_file(const char *path, const void *bytes, size_t size) {
  FILE *f = fopen(path, "wb");
  if (!f) return false;
  bool ok = fwrite(bytes, 1, size, f) == size;
  return fclose(f) == 0 && ok;
}

void tu_copy_tree(const char *from, const char *to) {
  struct stat st;
  if (stat(from, &st) != 0) return;
  if (S_ISDIR(st.st_mode)) {
    mkdir(to, 0755);
    DIR *d = opendir(from);
    struct dirent *e;
    while (d && (e = readdir(d))) {
      if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
      char a[4096], b[4096];
      snprintf(a, sizeof a, "%s/%s", from, e->d_name);
      snprintf(b, sizeof b, "%s/%s", to, e->d_name);
      tu_copy_tree(a, b);
    }
    if (d) closedir(d);
  } else {
    size_t n;
    uint8_t *bytes = tu_read_file(from, &n);
    if (bytes) tu_write_file(to, bytes, n);
    free(bytes);
  }
}

const char *tu_shared_data(void) {
  static char path[4096];
  const char *env = getenv("ARLUX_SHARED_DATA");
  snprintf(path, sizeof path, "%s", env && *env ? env : ARLUX_SOURCE_DIR "/../shared/data");
  struct stat st;
  return stat(path, &st) == 0 && S_ISDIR(st.st_mode) ? path : NULL;
}

int tu_skipped;

void tu_skip(const char *reason) {
  const char *ci = getenv("CI");
  if (ci && strcmp(ci, "true") == 0) fail_msg("CI=true: cannot skip: %s", reason);
  print_message("[  SKIPPED ] %s\n", reason);
  tu_skipped++;
  skip();
}

int tu_exit_code(int failures) { return failures ? 1 : tu_skipped ? TU_SKIP_RETURN_CODE : 0; }

void tu_write_box_obj(const char *path, const double lo[3], const double hi[3]) {
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  for (int c = 0; c < 8; c++) fprintf(f, "v %.6f %.6f %.6f\n", c & 1 ? hi[0] : lo[0], c & 2 ? hi[1] : lo[1], c & 4 ? hi[2] : lo[2]);
  fprintf(f, "vn -1 0 0\nvn 1 0 0\nvn 0 -1 0\nvn 0 1 0\nvn 0 0 1\nvn 0 0 -1\n");
  static const int faces[6][4] = {{1, 5, 7, 3}, {2, 4, 8, 6}, {1, 2, 6, 5}, {3, 7, 8, 4}, {5, 6, 8, 7}, {1, 3, 4, 2}};
  for (int i = 0; i < 6; i++)
    fprintf(f, "f %d//%d %d//%d %d//%d %d//%d\n", faces[i][0], i + 1, faces[i][1], i + 1, faces[i][2], i + 1, faces[i][3], i + 1);
  fclose(f);
}
