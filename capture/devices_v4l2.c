/* Listing V4L2 devices: every /dev/videoN, with its capabilities, formats, sizes and rates, its
 * exposure and gain controls, and its stable names under /dev/v4l. */
#include "arcapture.h"
#include "v4l2_ioctl.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>


static int compare_nodes(const void *a, const void *b) {
  return atoi((const char *)a + 10) - atoi((const char *)b + 10);
}

int ar_v4l2_nodes(char (*paths)[64], int max, int *count) {
  *count = 0;
  DIR *d = opendir("/dev");
  if (!d) return AR_OK;
  struct dirent *e;
  while ((e = readdir(d)) && *count < max) {
    if (strncmp(e->d_name, "video", 5) != 0 || !e->d_name[5]) continue;
    bool digits = true;
    for (const char *p = e->d_name + 5; *p; p++) digits &= *p >= '0' && *p <= '9';
    if (digits && strlen(e->d_name) < 40) snprintf(paths[(*count)++], 64, "/dev/%.40s", e->d_name);
  }
  closedir(d);
  qsort(paths, (size_t)*count, 64, compare_nodes);
  return AR_OK;
}

/* The symlink under dir that resolves to path, if any. */
static void stable_name(const char *dir, const char *path, char *out, size_t size) {
  out[0] = 0;
  DIR *d = opendir(dir);
  if (!d) return;
  char target[AR_PATH_MAX], link[AR_PATH_MAX + 300];
  if (!realpath(path, target)) snprintf(target, sizeof target, "%s", path);
  struct dirent *e;
  while ((e = readdir(d))) {
    if (e->d_name[0] == '.') continue;
    snprintf(link, sizeof link, "%s/%s", dir, e->d_name);
    char resolved[AR_PATH_MAX];
    if (realpath(link, resolved) && strcmp(resolved, target) == 0) {
      snprintf(out, size, "%.1000s", link);
      break;
    }
  }
  closedir(d);
}

static void list_sizes(int fd, ar_v4l2_format_desc *f) {
  for (uint32_t i = 0; f->n_sizes < AR_V4L2_MAX_SIZES; i++) {
    struct v4l2_frmsizeenum z = {.index = i, .pixel_format = f->fourcc};
    if (ar_xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &z) != 0) break;
    ar_v4l2_size *s = &f->sizes[f->n_sizes++];
    memset(s, 0, sizeof *s);
    if (z.type == V4L2_FRMSIZE_TYPE_DISCRETE) s->width = (int)z.discrete.width, s->height = (int)z.discrete.height;
    else s->width = (int)z.stepwise.max_width, s->height = (int)z.stepwise.max_height; /* the largest */
    for (uint32_t k = 0; s->n_rates < AR_V4L2_MAX_RATES; k++) {
      struct v4l2_frmivalenum v = {.index = k, .pixel_format = f->fourcc, .width = (uint32_t)s->width, .height = (uint32_t)s->height};
      if (ar_xioctl(fd, VIDIOC_ENUM_FRAMEINTERVALS, &v) != 0 || v.type != V4L2_FRMIVAL_TYPE_DISCRETE || !v.discrete.numerator) break;
      s->fps[s->n_rates++] = (double)v.discrete.denominator / v.discrete.numerator;
    }
    if (z.type != V4L2_FRMSIZE_TYPE_DISCRETE) break;
  }
}

static void list_controls(int fd, ar_v4l2_device *d) {
  static const uint32_t ids[] = {V4L2_CID_EXPOSURE_AUTO, V4L2_CID_EXPOSURE_ABSOLUTE, V4L2_CID_GAIN};
  for (size_t i = 0; i < sizeof ids / sizeof ids[0] && d->n_controls < AR_V4L2_MAX_CONTROLS; i++) {
    struct v4l2_queryctrl q = {.id = ids[i]};
    if (ar_xioctl(fd, VIDIOC_QUERYCTRL, &q) != 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED)) continue;
    ar_v4l2_control_desc *c = &d->controls[d->n_controls++];
    c->id = q.id;
    snprintf(c->name, sizeof c->name, "%s", (const char *)q.name);
    c->minimum = q.minimum, c->maximum = q.maximum, c->step = q.step, c->default_value = q.default_value;
  }
}

void ar_v4l2_device_path(const char *name, char *out, size_t size) {
  bool number = name[0] != 0;
  for (const char *p = name; *p; p++) number &= *p >= '0' && *p <= '9';
  if (number) {
    snprintf(out, size, "/dev/video%s", name);
    return;
  }
  if (!strchr(name, '/')) /* a bare stable name */
    for (int k = 0; k < 2; k++) {
      snprintf(out, size, "/dev/v4l/%s/%s", k ? "by-path" : "by-id", name);
      if (access(out, F_OK) == 0) return;
    }
  snprintf(out, size, "%s", name);
}

int ar_v4l2_describe(const char *device, ar_v4l2_device *d) {
  memset(d, 0, sizeof *d);
  ar_v4l2_device_path(device, d->path, sizeof d->path);
  int fd = open(d->path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    ar_log(AR_LOG_ERROR, "%s: cannot be opened: %s", d->path, strerror(errno));
    return ar_error_from_errno(errno);
  }
  struct v4l2_capability cap;
  memset(&cap, 0, sizeof cap);
  if (ar_xioctl(fd, VIDIOC_QUERYCAP, &cap) != 0) {
    close(fd);
    ar_log(AR_LOG_ERROR, "%s: not a V4L2 device", d->path);
    return AR_EINVAL;
  }
  snprintf(d->driver, sizeof d->driver, "%s", (const char *)cap.driver);
  snprintf(d->card, sizeof d->card, "%s", (const char *)cap.card);
  snprintf(d->bus, sizeof d->bus, "%s", (const char *)cap.bus_info);
  uint32_t caps = cap.capabilities & V4L2_CAP_DEVICE_CAPS ? cap.device_caps : cap.capabilities;
  d->capture = (caps & V4L2_CAP_VIDEO_CAPTURE) != 0;
  for (uint32_t i = 0; d->capture && d->n_formats < AR_V4L2_MAX_FORMATS; i++) {
    struct v4l2_fmtdesc f = {.index = i, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE};
    if (ar_xioctl(fd, VIDIOC_ENUM_FMT, &f) != 0) break;
    ar_v4l2_format_desc *fd_ = &d->formats[d->n_formats++];
    fd_->fourcc = f.pixelformat;
    snprintf(fd_->description, sizeof fd_->description, "%s", (const char *)f.description);
    list_sizes(fd, fd_);
  }
  if (d->capture) list_controls(fd, d);
  close(fd);
  stable_name("/dev/v4l/by-id", d->path, d->by_id, sizeof d->by_id);
  stable_name("/dev/v4l/by-path", d->path, d->by_path, sizeof d->by_path);
  return AR_OK;
}
