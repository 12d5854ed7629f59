/* Whole-file I/O: reading, atomic writing, directory creation, CRC-32. */
#include "arcapture.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

uint32_t ar_crc32(const void *bytes, size_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  const Bytef *p = bytes;
  while (size > 0) { /* zlib takes uInt lengths */
    uInt chunk = size > (1u << 30) ? (1u << 30) : (uInt)size;
    crc = crc32(crc, p, chunk);
    p += chunk;
    size -= chunk;
  }
  return (uint32_t)crc;
}

/* write(2) until done; returns 0 or an AR_* code from errno. */
static int write_all(int fd, const void *bytes, size_t size) {
  const uint8_t *p = bytes;
  while (size > 0) {
    ssize_t n = write(fd, p, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return ar_error_from_errno(errno);
    }
    p += n;
    size -= (size_t)n;
  }
  return AR_OK;
}

int ar_file_write_atomic(const char *path, const void *bytes, size_t size) {
  char tmp[AR_PATH_MAX + 8];
  if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp) return AR_ERANGE;
  int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return ar_error_from_errno(errno);
  int rc = write_all(fd, bytes, size);
  if (!rc && fsync(fd) != 0) rc = ar_error_from_errno(errno);
  if (close(fd) != 0 && !rc) rc = ar_error_from_errno(errno);
  if (!rc && rename(tmp, path) != 0) rc = ar_error_from_errno(errno);
  if (rc) unlink(tmp);
  return rc;
}

int ar_mkdirs(const char *path) {
  char buf[AR_PATH_MAX];
  if (snprintf(buf, sizeof buf, "%s", path) >= (int)sizeof buf) return AR_ERANGE;
  for (char *p = buf + 1; *p; p++) {
    if (*p != '/') continue;
    *p = 0;
    if (mkdir(buf, 0755) != 0 && errno != EEXIST) return ar_error_from_errno(errno);
    *p = '/';
  }
  if (mkdir(buf, 0755) != 0 && errno != EEXIST) return ar_error_from_errno(errno);
  return AR_OK;
}
