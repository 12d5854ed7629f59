/* Helpers for the tests: temporary directories, files, the shared data folder. */
#ifndef AR_TEST_UTIL_H
#define AR_TEST_UTIL_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>
#include <cmocka.h>

/* Creates a fresh directory under $TMPDIR (or /tmp); out gets its path. */
void tu_make_temp_dir(char *out, size_t size, const char *tag);
/* cmocka group set-up and tear-down for a test file that needs one scratch directory: the set-up
 * makes a fresh one (tagged with the test program's name) in tu_scratch, the tear-down removes it. */
extern char tu_scratch[512];
int tu_scratch_setup(void **state);
int tu_scratch_teardown(void **state);
/* rm -rf. */
void tu_remove_tree(const char *path);
/* Whole file into a malloc'ed buffer (NUL-terminated); NULL on failure. */
uint8_t *tu_read_file(const char *path, size_t *size);
bool tu_write_file(const char *path, const void *bytes, size_t size);
/* Copies a directory tree. */
void tu_copy_tree(const char *from, const char *to);
/* The shared data folder (ARLUX_SHARED_DATA or the one beside the checkout), or NULL if absent. */
const char *tu_shared_data(void);
/* An OBJ of the axis-aligned box lo..hi: outward faces, counter-clockwise, each with its own normal
 * (a hard edge; without normals the loader would smooth them over the 8 shared corners). */
void tu_write_box_obj(const char *path, const double lo[3], const double hi[3]);
/* A skip that shows: the test reports it and the program's exit code (tu_exit_code) becomes
 * TU_SKIP_RETURN_CODE, which CTest's SKIP_RETURN_CODE turns into "Skipped". Under CI=true it fails
 * instead (the data or display should be there). Returns only under cmocka's skip(). */
#define TU_SKIP_RETURN_CODE 77
extern int tu_skipped;
void tu_skip(const char *reason);
/* main's exit code: 1 on failures, TU_SKIP_RETURN_CODE when something was skipped, else 0. */
int tu_exit_code(int failures);
#endif
