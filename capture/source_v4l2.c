/* V4L2 capture through the kernel's own ioctls (no libv4l2 emulation): open, negotiate, mmap
 * streaming with poll, and the mirror-image teardown (after v4l-utils' capture-example.c). */
#include "arcapture.h"
#include "v4l2_ioctl.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#define MAX_BUFFERS 8

struct ar_v4l2 {
  char path[AR_PATH_MAX];
  char card[32], bus[32]; /* the model and where it is plugged in (QUERYCAP) */
  int fd;
  int n_buffers, timeout_ms;
  void *map[MAX_BUFFERS];
  size_t length[MAX_BUFFERS];
  bool streaming;
  ar_v4l2_format format;
  uint8_t *copy; /* the frame handed out, sized at open */
  size_t copy_cap;
  int eio_run;
  bool warned_short, warned_time, have_driver_t;
  int64_t last_driver_t_ns;
};



static int check_capture_node(ar_v4l2 *v) {
  struct v4l2_capability cap;
  memset(&cap, 0, sizeof cap);
  if (ar_xioctl(v->fd, VIDIOC_QUERYCAP, &cap) != 0) {
    ar_log(AR_LOG_ERROR, "%s: not a V4L2 device (%s)", v->path, strerror(errno));
    return AR_EINVAL;
  }
  snprintf(v->card, sizeof v->card, "%.31s", (const char *)cap.card);
  snprintf(v->bus, sizeof v->bus, "%.31s", (const char *)cap.bus_info);
  uint32_t caps = cap.capabilities & V4L2_CAP_DEVICE_CAPS ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
    ar_log(AR_LOG_ERROR, "%s: not a video capture node (a UVC metadata node?)", v->path);
    return AR_EINVAL;
  }
  if (!(caps & V4L2_CAP_STREAMING)) {
    ar_log(AR_LOG_ERROR, "%s: no streaming I/O", v->path);
    return AR_EINVAL;
  }
  return AR_OK;
}

static int negotiate(ar_v4l2 *v, const ar_v4l2_desc *d) {
  struct v4l2_format f;
  memset(&f, 0, sizeof f);
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  f.fmt.pix.width = (uint32_t)(d->width > 0 ? d->width : 640);
  f.fmt.pix.height = (uint32_t)(d->height > 0 ? d->height : 480);
  f.fmt.pix.pixelformat = d->fourcc ? d->fourcc : V4L2_PIX_FMT_MJPEG;
  f.fmt.pix.field = V4L2_FIELD_ANY;
  uint32_t asked = f.fmt.pix.pixelformat, aw = f.fmt.pix.width, ah = f.fmt.pix.height;
  if (ar_xioctl(v->fd, VIDIOC_S_FMT, &f) != 0) {
    ar_log(AR_LOG_ERROR, "%s: VIDIOC_S_FMT refused: %s", v->path, strerror(errno));
    return AR_EIO;
  }
  if (f.fmt.pix.pixelformat != asked || f.fmt.pix.width != aw || f.fmt.pix.height != ah)
    ar_log(AR_LOG_WARN, "%s: the driver set %ux%u %.4s instead of %ux%u %.4s; using that", v->path, f.fmt.pix.width,
           f.fmt.pix.height, (const char *)&f.fmt.pix.pixelformat, aw, ah, (const char *)&asked);
  v->format = (ar_v4l2_format){.width = (int)f.fmt.pix.width, .height = (int)f.fmt.pix.height,
                               .fourcc = f.fmt.pix.pixelformat, .stride = f.fmt.pix.bytesperline};
  if (v->format.stride == 0 && v->format.fourcc == V4L2_PIX_FMT_YUYV) v->format.stride = (size_t)v->format.width * 2;
  if (v->format.stride == 0 && v->format.fourcc == V4L2_PIX_FMT_GREY) v->format.stride = (size_t)v->format.width;
  struct v4l2_streamparm p;
  memset(&p, 0, sizeof p);
  p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (d->fps > 0) {
    p.parm.capture.timeperframe.numerator = 1000;
    p.parm.capture.timeperframe.denominator = (uint32_t)(d->fps * 1000);
    ar_xioctl(v->fd, VIDIOC_S_PARM, &p);
  }
  if (ar_xioctl(v->fd, VIDIOC_G_PARM, &p) == 0 && p.parm.capture.timeperframe.numerator)
    v->format.fps = (double)p.parm.capture.timeperframe.denominator / p.parm.capture.timeperframe.numerator;
  return AR_OK;
}

static int map_buffers(ar_v4l2 *v, int count) {
  struct v4l2_requestbuffers req;
  memset(&req, 0, sizeof req);
  req.count = (uint32_t)count, req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE, req.memory = V4L2_MEMORY_MMAP;
  if (ar_xioctl(v->fd, VIDIOC_REQBUFS, &req) != 0 || req.count < 2) {
    ar_log(AR_LOG_ERROR, "%s: cannot get mmap buffers", v->path);
    return AR_EIO;
  }
  v->n_buffers = req.count > MAX_BUFFERS ? MAX_BUFFERS : (int)req.count;
  for (int i = 0; i < v->n_buffers; i++) {
    struct v4l2_buffer b;
    memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE, b.memory = V4L2_MEMORY_MMAP, b.index = (uint32_t)i;
    if (ar_xioctl(v->fd, VIDIOC_QUERYBUF, &b) != 0) return AR_EIO;
    v->map[i] = mmap(NULL, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, v->fd, b.m.offset);
    if (v->map[i] == MAP_FAILED) {
      v->map[i] = NULL;
      return AR_EIO;
    }
    v->length[i] = b.length;
    if (b.length > v->copy_cap) v->copy_cap = b.length;
    if (ar_xioctl(v->fd, VIDIOC_QBUF, &b) != 0) return AR_EIO;
  }
  v->copy = malloc(v->copy_cap);
  return v->copy ? AR_OK : AR_ENOMEM;
}

static int start(ar_v4l2 *v) {
  enum v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (ar_xioctl(v->fd, VIDIOC_STREAMON, &type) != 0) {
    if (errno == ENOSPC) {
      ar_log(AR_LOG_ERROR, "%s: STREAMON: not enough USB bandwidth; use MJPEG, a lower frame rate or size, "
             "or another USB port/controller", v->path);
      return AR_EBUSY;
    }
    ar_log(AR_LOG_ERROR, "%s: STREAMON: %s", v->path, strerror(errno));
    return ar_error_from_errno(errno);
  }
  v->streaming = true;
  return AR_OK;
}

int ar_v4l2_open(ar_v4l2 **out, const ar_v4l2_desc *d) {
  *out = NULL;
  if (!d || !d->device) return AR_EINVAL;
  ar_v4l2 *v = calloc(1, sizeof *v);
  if (!v) return AR_ENOMEM;
  ar_v4l2_device_path(d->device, v->path, sizeof v->path);
  v->timeout_ms = d->timeout_ms > 0 ? d->timeout_ms : 1000;
  v->fd = open(v->path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
  int rc = AR_OK;
  if (v->fd < 0) {
    int err = errno;
    if (err == ENOENT) ar_log(AR_LOG_ERROR, "%s: no such camera (`arlux devices` lists them)", v->path);
    else ar_log(AR_LOG_ERROR, "%s: the camera cannot be opened: %s", v->path, strerror(err));
    rc = ar_error_from_errno(err);
  }
  int count = d->buffers >= 4 && d->buffers <= MAX_BUFFERS ? d->buffers : 4;
  if (!rc) rc = check_capture_node(v);
  if (!rc) rc = negotiate(v, d);
  if (!rc) rc = map_buffers(v, count);
  if (!rc) rc = start(v);
  if (rc) {
    ar_v4l2_close(v);
    return rc;
  }
  *out = v;
  return AR_OK;
}

void ar_v4l2_format_of(const ar_v4l2 *v, ar_v4l2_format *out) { *out = v->format; }

/* Waits for a frame: AR_OK when one is ready, AR_ETIMEDOUT, or AR_ENODEV on error bits. */
static int wait_frame(ar_v4l2 *v) {
  struct pollfd p = {.fd = v->fd, .events = POLLIN};
  int r;
  do r = poll(&p, 1, v->timeout_ms);
  while (r < 0 && errno == EINTR);
  if (r == 0) return AR_ETIMEDOUT;
  if (r < 0 || (p.revents & (POLLERR | POLLHUP | POLLNVAL))) return AR_ENODEV;
  return AR_OK;
}

/* After this many EIO from DQBUF in a row the stream is restarted (UVC devices recover from a
 * transfer error storm by STREAMOFF, re-queueing and STREAMON). */
#define EIO_RESTART_RUN 5

static int restart(ar_v4l2 *v, const char *why) {
  enum v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  ar_xioctl(v->fd, VIDIOC_STREAMOFF, &type); /* returns every buffer to us */
  v->streaming = false;
  for (int i = 0; i < v->n_buffers; i++) {
    struct v4l2_buffer b = {.type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP, .index = (uint32_t)i};
    if (ar_xioctl(v->fd, VIDIOC_QBUF, &b) != 0) return AR_EIO;
  }
  int rc = start(v);
  if (!rc) ar_log(AR_LOG_WARN, "%s: streaming restarted after %s", v->path, why);
  return rc;
}

int ar_v4l2_restart(ar_v4l2 *v, const char *why) { return v ? restart(v, why) : AR_EINVAL; }

/* The driver's timestamp going backwards, repeating, or jumping more than a second: flagged (pairing
 * and pacing use our monotonic time only), said once a device. */
static uint32_t check_driver_time(ar_v4l2 *v, int64_t t_ns) {
  bool odd = v->have_driver_t && (t_ns <= v->last_driver_t_ns || t_ns - v->last_driver_t_ns > 1000000000LL);
  if (odd && !v->warned_time)
    ar_log(AR_LOG_WARN, "%s: the driver's timestamp went from %.3f s to %.3f s: frame flagged (our clock is used)",
           v->path, (double)v->last_driver_t_ns * 1e-9, (double)t_ns * 1e-9);
  v->warned_time |= odd;
  v->have_driver_t = true, v->last_driver_t_ns = t_ns;
  return odd ? AR_FRAME_TIME_SUSPECT : 0;
}

/* An uncompressed frame with fewer bytes than its rows need (a short buffer): said once, dropped. */
static bool short_raw(ar_v4l2 *v, uint32_t bytesused) {
  uint32_t f = v->format.fourcc;
  size_t need = v->format.stride * (size_t)v->format.height;
  if (f == V4L2_PIX_FMT_MJPEG || bytesused == 0 || bytesused >= need) return false;
  if (!v->warned_short)
    ar_log(AR_LOG_WARN, "%s: a short buffer (%u of the %zu bytes of %d rows of %zu): dropped", v->path, bytesused, need,
           v->format.height, v->format.stride);
  v->warned_short = true;
  return true;
}

int ar_v4l2_next(ar_v4l2 *v, ar_frame_meta *m, const uint8_t **bytes, size_t *size) {
  *bytes = NULL, *size = 0;
  ar_frame_meta_init(m);
  for (;;) {
    int rc = wait_frame(v);
    if (rc) {
      if (rc == AR_ENODEV) ar_log(AR_LOG_ERROR, "%s: the device was lost", v->path);
      return rc;
    }
    struct v4l2_buffer b;
    memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE, b.memory = V4L2_MEMORY_MMAP;
    if (ar_xioctl(v->fd, VIDIOC_DQBUF, &b) != 0) {
      if (errno == EAGAIN) continue; /* not an error, not a drop */
      if (errno == ENODEV) return AR_ENODEV;
      if (errno == EIO) {
        if (v->eio_run++ == 0) ar_log(AR_LOG_WARN, "%s: EIO from DQBUF", v->path);
        if (v->eio_run >= EIO_RESTART_RUN) {
          v->eio_run = 0;
          char why[48];
          snprintf(why, sizeof why, "%d EIO in a row", EIO_RESTART_RUN);
          int rc = restart(v, why);
          if (rc) return rc;
        }
        return AR_EIO;
      }
      return ar_error_from_errno(errno);
    }
    v->eio_run = 0;
    int64_t now = ar_now_ns();
    bool bad = b.index >= (uint32_t)v->n_buffers || (b.flags & V4L2_BUF_FLAG_ERROR) || b.bytesused == 0 ||
               (b.index < (uint32_t)v->n_buffers && b.bytesused > v->length[b.index]) || short_raw(v, b.bytesused);
    if (!bad) { /* copy bytes and metadata before the buffer goes back (the kernel clears it) */
      memcpy(v->copy, v->map[b.index], b.bytesused);
      m->sequence = b.sequence;
      m->t_ns = now;
      m->driver_t_ns = (int64_t)b.timestamp.tv_sec * 1000000000LL + (int64_t)b.timestamp.tv_usec * 1000;
      m->flags |= check_driver_time(v, m->driver_t_ns);
      *bytes = v->copy, *size = b.bytesused;
    }
    if (b.index < (uint32_t)v->n_buffers) ar_xioctl(v->fd, VIDIOC_QBUF, &b);
    return bad ? AR_EIO : AR_OK;
  }
}

/* Manual mode and the absolute exposure in one S_EXT_CTRLS (camera class), read back with
 * G_EXT_CTRLS; AR_ENOTSUP-like -1 when the driver has no extended controls. */
static int set_exposure_ext(ar_v4l2 *v, int32_t value_100us, int64_t *readback_us) {
  struct v4l2_ext_control c[2] = {{.id = V4L2_CID_EXPOSURE_AUTO, .value = V4L2_EXPOSURE_MANUAL},
                                  {.id = V4L2_CID_EXPOSURE_ABSOLUTE, .value = value_100us}};
  struct v4l2_ext_controls cs = {.which = V4L2_CTRL_WHICH_CUR_VAL, .count = 2, .controls = c};
  if (ar_xioctl(v->fd, VIDIOC_S_EXT_CTRLS, &cs) != 0) return errno == ENOTTY ? -1 : AR_EINVAL;
  struct v4l2_ext_controls get = {.which = V4L2_CTRL_WHICH_CUR_VAL, .count = 1, .controls = &c[1]};
  c[1].value = 0;
  if (ar_xioctl(v->fd, VIDIOC_G_EXT_CTRLS, &get) != 0) return AR_EIO;
  if (readback_us) *readback_us = (int64_t)c[1].value * 100;
  return AR_OK;
}

int ar_v4l2_exposure_range(ar_v4l2 *v, int64_t *min_us, int64_t *max_us) {
  struct v4l2_queryctrl q = {.id = V4L2_CID_EXPOSURE_ABSOLUTE};
  if (ar_xioctl(v->fd, VIDIOC_QUERYCTRL, &q) != 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED)) return AR_ENOTFOUND;
  *min_us = (int64_t)(q.minimum > 0 ? q.minimum : 1) * 100, *max_us = (int64_t)q.maximum * 100;
  return AR_OK;
}

int ar_v4l2_set_exposure(ar_v4l2 *v, int64_t us, int64_t *readback_us) {
  int64_t lo, hi;
  if (ar_v4l2_exposure_range(v, &lo, &hi) == AR_OK && (us < lo || us > hi)) {
    int64_t to = us < lo ? lo : hi;
    ar_log(AR_LOG_WARN, "%s: exposure %lld us is outside the camera's %lld..%lld us: %lld us asked", v->path,
           (long long)us, (long long)lo, (long long)hi, (long long)to);
    us = to;
  }
  int ext = set_exposure_ext(v, (int32_t)((us + 50) / 100), readback_us);
  if (ext == AR_OK) return AR_OK;
  if (ext != -1) {
    ar_log(AR_LOG_ERROR, "%s: manual exposure %lld us refused (S_EXT_CTRLS): %s", v->path, (long long)us, strerror(errno));
    return ext;
  }
  struct v4l2_control c = {.id = V4L2_CID_EXPOSURE_AUTO, .value = V4L2_EXPOSURE_MANUAL}; /* old drivers */
  if (ar_xioctl(v->fd, VIDIOC_S_CTRL, &c) != 0) {
    ar_log(AR_LOG_ERROR, "%s: manual exposure refused: %s", v->path, strerror(errno));
    return AR_EINVAL;
  }
  c = (struct v4l2_control){.id = V4L2_CID_EXPOSURE_ABSOLUTE, .value = (int32_t)((us + 50) / 100)};
  if (ar_xioctl(v->fd, VIDIOC_S_CTRL, &c) != 0) {
    ar_log(AR_LOG_ERROR, "%s: exposure %lld us refused: %s", v->path, (long long)us, strerror(errno));
    return AR_EINVAL;
  }
  c.value = 0;
  if (ar_xioctl(v->fd, VIDIOC_G_CTRL, &c) != 0) return AR_EIO;
  if (readback_us) *readback_us = (int64_t)c.value * 100;
  return AR_OK;
}

int ar_v4l2_get_exposure(ar_v4l2 *v, int64_t *us) {
  struct v4l2_control c = {.id = V4L2_CID_EXPOSURE_ABSOLUTE};
  if (ar_xioctl(v->fd, VIDIOC_G_CTRL, &c) != 0) return AR_ENOTFOUND;
  *us = (int64_t)c.value * 100;
  return AR_OK;
}

void ar_v4l2_close(ar_v4l2 *v) {
  if (!v) return;
  if (v->streaming) {
    enum v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    ar_xioctl(v->fd, VIDIOC_STREAMOFF, &type);
  }
  for (int i = 0; i < v->n_buffers; i++)
    if (v->map[i]) munmap(v->map[i], v->length[i]);
  if (v->fd >= 0) close(v->fd);
  free(v->copy);
  free(v);
}

int ar_v4l2_fd(const ar_v4l2 *v) { return v->fd; }
const char *ar_v4l2_card(const ar_v4l2 *v) { return v->card; }
const char *ar_v4l2_bus(const ar_v4l2 *v) { return v->bus; }

const char *ar_v4l2_path(const ar_v4l2 *v) { return v->path; }
