/* Internal to capture: ioctl retried on EINTR (FFmpeg's and capture-example's xioctl). */
#ifndef AR_V4L2_IOCTL_H
#define AR_V4L2_IOCTL_H

#include <errno.h>
#include <sys/ioctl.h>

static inline int ar_xioctl(int fd, unsigned long request, void *arg) {
  int r;
  do r = ioctl(fd, request, arg);
  while (r == -1 && errno == EINTR);
  return r;
}
#endif
