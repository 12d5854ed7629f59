/* Shared by the fuzz targets: every parser of arlux that reads a file gets the fuzzer's bytes as
 * that file, in a scratch folder of the process (in /dev/shm when it exists). */
#ifndef AR_FUZZ_COMMON_H
#define AR_FUZZ_COMMON_H

#include <stddef.h>
#include <stdint.h>

/* The scratch folder (made on the first call). */
const char *fuzz_dir(void);
/* Writes bytes as fuzz_dir()/name (folders in name must exist) and returns its path (static). */
const char *fuzz_file(const char *name, const uint8_t *data, size_t size);
/* A minimal valid session in fuzz_dir()/s: manifest, one MJPG stream of 2 frames, events; returns s. */
const char *fuzz_session(void);
#endif
