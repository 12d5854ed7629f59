/* A fake V4L2 camera for tests: a shared library preloaded into the test process. For paths
 * "/dev/video*" it answers open, close, ioctl, mmap, munmap and poll with the real videodev2.h
 * structures (S/G/TRY_EXT_CTRLS and S/G_CTRL for the exposure controls among them), serving the
 * frames of a recorded session; everything else goes to the C library.
 * Configured from the environment at each open:
 *   ARLUX_FAKE_V4L2_DIR      session directory; /dev/video0 serves its scene stream (or
 *                            ARLUX_FAKE_V4L2_STREAM), /dev/video1 its probe stream (or _STREAM1)
 *   ARLUX_FAKE_V4L2_SIZE     WxH the driver answers S_FMT with (default: what was asked);
 *                            ARLUX_FAKE_V4L2_SIZE1 for /dev/video1 (default: _SIZE)
 *   ARLUX_FAKE_V4L2_FORMAT   YUYV or GREY: the only format the driver has (listed, and answered to
 *                            S_FMT whatever was asked); the recorded JPEGs are decoded and served as
 *                            YUYV (BT.601, limited range) or GREY (full-range luma)
 *   ARLUX_FAKE_V4L2_PAD N    with FORMAT: N bytes of padding after each row (bytesperline > width)
 *   ARLUX_FAKE_V4L2_SHORT_EVERY N  each Nth DQBUF fills half the frame (bytesused halved)
 *   ARLUX_FAKE_V4L2_TIME_BACK_AT K  frame K's driver timestamp 0.5 s before the one before it
 *   ARLUX_FAKE_V4L2_TIME_JUMP_AT K  from frame K on, the driver's timestamps 2 s later
 *   ARLUX_FAKE_V4L2_TWINS    both nodes the same model (card, driver); by default /dev/video1 is
 *                            another model; the bus (USB port) always differs
 *   ARLUX_FAKE_V4L2_EIO_EVERY, _BADBUF_EVERY (error flag), _EMPTY_EVERY (bytesused 0): fault each Nth DQBUF
 *   ARLUX_FAKE_V4L2_UNPLUG_AFTER K   ENODEV and POLLERR|POLLHUP after K frames
 *   ARLUX_FAKE_V4L2_UNPLUG_ONLY N    the unplug for /dev/videoN alone (default: every node)
 *   ARLUX_FAKE_V4L2_FPS F    frames paced as a camera's: frame k is ready k / F s after STREAMON,
 *                            and frames due while every buffer was full are lost (the sequence
 *                            jumps), as a driver drops them (default: each frame at once)
 *   ARLUX_FAKE_V4L2_ENOSPC   STREAMON fails with ENOSPC
 *   ARLUX_FAKE_V4L2_META     the node is a UVC metadata node
 *   ARLUX_FAKE_V4L2_EIO_STUCK_AT K  every DQBUF from the Kth fails with EIO until the stream is
 *                            restarted (STREAMOFF, STREAMON), as a UVC transfer error storm
 *   ARLUX_FAKE_V4L2_NO_EXT_CTRLS  no G/S_EXT_CTRLS (ENOTTY), as old drivers
 *   ARLUX_FAKE_V4L2_LATENCY K  the exposure control lands K frames late (0..6) and each frame served
 *                            is the next recorded one whose true exposure (the session's
 *                            truth/probe_frames.csv) is the one in effect, so brightness follows
 *                            the exposure the driver has applied; as many frames as recorded
 *   ARLUX_FAKE_V4L2_LOOP     after the last recorded frame the first again (sequence and time go on):
 *                            a camera that never runs out
 * After the last frame poll times out (a stall), unless LOOP.
 * While ARLUX_FAKE_V4L2_DIR is set, a listing of /dev (opendir, readdir) shows video0 and video1
 * after the real entries, so that `arlux devices` finds the fake cameras. */
#define _GNU_SOURCE
#include <dirent.h>
#include <dlfcn.h>
#include <turbojpeg.h>
#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

/* The C library's function of that name (a data-to-function pointer copy ISO C allows via memcpy). */
#define REAL(fn, name)                      \
  do {                                      \
    if (!(fn)) {                            \
      void *sym = dlsym(RTLD_NEXT, (name)); \
      memcpy(&(fn), &sym, sizeof(fn));      \
    }                                       \
  } while (0)

#define BUFS 8
#define BUF_SIZE (2u << 20)
#define MAX_FRAMES 4096

typedef struct fake {
  int fd;
  char dir[1024];
  char files[MAX_FRAMES][64];
  int n_files, next_file;
  int width, height, answer_w, answer_h;
  int eio_every, badbuf_every, empty_every, unplug_after, dq_count;
  bool enospc, meta, streaming, unplugged;
  int n_bufs;
  uint8_t *mem[BUFS];
  bool queued[BUFS];
  int exposure_100us, exposure_auto;
  int eio_stuck_at;                  /* 0: never */
  bool stuck, no_ext_ctrls;
  int latency;                       /* -1: frames in recorded order */
  int true_us[MAX_FRAMES];           /* each recorded frame's exposure in effect */
  int applied_100us[MAX_FRAMES];     /* the control's value at each dequeue */
  int served;
  int minor;
  uint32_t fourcc;                   /* what S_FMT answers: MJPEG, or ARLUX_FAKE_V4L2_FORMAT */
  int pad, short_every, time_back_at, time_jump_at;
  bool twins;
  double fps;                        /* 0: no pacing */
  bool loop;
  int64_t stream_on_ns;
  uint8_t *rgb;                      /* a decoded frame, for YUYV and GREY */
} fake;

#define DEVICES 2
static fake *devs[DEVICES]; /* /dev/video0 and /dev/video1 */

static fake *find(int fd) {
  for (int i = 0; i < DEVICES; i++)
    if (devs[i] && devs[i]->fd == fd) return devs[i];
  return NULL;
}

static int env_int(const char *name) {
  const char *v = getenv(name);
  return v ? atoi(v) : 0;
}

static void load_index(fake *f, int minor) {
  const char *stream = getenv(minor ? "ARLUX_FAKE_V4L2_STREAM1" : "ARLUX_FAKE_V4L2_STREAM");
  if (!stream) stream = minor ? "probe" : "scene";
  char path[1200];
  snprintf(path, sizeof path, "%s/%s/frames.csv", f->dir, stream ? stream : "scene");
  snprintf(f->dir + strlen(f->dir), sizeof f->dir - strlen(f->dir), "/%s", stream ? stream : "scene");
  FILE *in = fopen(path, "r");
  char line[512];
  while (in && fgets(line, sizeof line, in) && f->n_files < MAX_FRAMES) {
    char *comma = strchr(line, ',');
    if (line[0] == '#' || !comma) continue;
    size_t len = strcspn(comma + 1, ",\n");
    snprintf(f->files[f->n_files++], 64, "%.*s", (int)len, comma + 1);
  }
  if (in) fclose(in);
}

/* The true exposure of each recorded frame (truth/probe_frames.csv, column 3, in index order). */
static void load_true_exposures(fake *f, const char *session) {
  char path[1200], line[256];
  snprintf(path, sizeof path, "%s/truth/probe_frames.csv", session);
  FILE *in = fopen(path, "r");
  int n = 0;
  while (in && fgets(line, sizeof line, in) && n < MAX_FRAMES) {
    long long t, seq;
    int us;
    if (line[0] != '#' && sscanf(line, "%lld,%lld,%d", &t, &seq, &us) == 3) f->true_us[n++] = us;
  }
  if (in) fclose(in);
  if (n < f->n_files) f->latency = -1; /* no truth: recorded order */
}

/* The recorded frame to serve now: in order, or (with a latency) the next one, cyclically, whose
 * true exposure is the one the control had `latency` dequeues ago. */
static int pick_file(fake *f) {
  if (f->latency < 0) return f->next_file % f->n_files;
  int k = f->served;
  f->applied_100us[k % MAX_FRAMES] = f->exposure_100us;
  int in_effect = 100 * f->applied_100us[(k >= f->latency ? k - f->latency : 0) % MAX_FRAMES];
  for (int i = 0; i < f->n_files; i++) {
    int j = (f->next_file + i) % f->n_files;
    if (f->true_us[j] == in_effect) return j;
  }
  return f->next_file % f->n_files; /* no recorded frame of that exposure */
}

int open(const char *path, int flags, ...) {
  static int (*real)(const char *, int, ...);
  REAL(real, "open");
  va_list ap;
  va_start(ap, flags);
  int mode = (flags & O_CREAT) ? va_arg(ap, int) : 0;
  va_end(ap);
  if (strncmp(path, "/dev/video", 10) != 0) return real(path, flags, mode);
  int minor = atoi(path + 10);
  if (minor < 0 || minor >= DEVICES) {
    errno = ENOENT;
    return -1;
  }
  if (devs[minor]) {
    errno = EBUSY;
    return -1;
  }
  const char *dir = getenv("ARLUX_FAKE_V4L2_DIR");
  if (!dir) {
    errno = ENOENT;
    return -1;
  }
  fake *f = calloc(1, sizeof *f);
  snprintf(f->dir, sizeof f->dir, "%s", dir);
  load_index(f, minor);
  const char *size = minor && getenv("ARLUX_FAKE_V4L2_SIZE1") ? getenv("ARLUX_FAKE_V4L2_SIZE1") : getenv("ARLUX_FAKE_V4L2_SIZE");
  if (size) sscanf(size, "%dx%d", &f->answer_w, &f->answer_h);
  f->eio_every = env_int("ARLUX_FAKE_V4L2_EIO_EVERY"), f->badbuf_every = env_int("ARLUX_FAKE_V4L2_BADBUF_EVERY");
  f->empty_every = env_int("ARLUX_FAKE_V4L2_EMPTY_EVERY"), f->unplug_after = env_int("ARLUX_FAKE_V4L2_UNPLUG_AFTER");
  f->enospc = env_int("ARLUX_FAKE_V4L2_ENOSPC"), f->meta = env_int("ARLUX_FAKE_V4L2_META");
  f->exposure_auto = V4L2_EXPOSURE_APERTURE_PRIORITY, f->exposure_100us = 100;
  f->eio_stuck_at = env_int("ARLUX_FAKE_V4L2_EIO_STUCK_AT"), f->no_ext_ctrls = env_int("ARLUX_FAKE_V4L2_NO_EXT_CTRLS");
  f->latency = getenv("ARLUX_FAKE_V4L2_LATENCY") ? env_int("ARLUX_FAKE_V4L2_LATENCY") : -1;
  const char *format = getenv("ARLUX_FAKE_V4L2_FORMAT");
  f->fourcc = format && strcmp(format, "YUYV") == 0   ? V4L2_PIX_FMT_YUYV
              : format && strcmp(format, "GREY") == 0 ? V4L2_PIX_FMT_GREY
                                                       : V4L2_PIX_FMT_MJPEG;
  f->pad = env_int("ARLUX_FAKE_V4L2_PAD"), f->short_every = env_int("ARLUX_FAKE_V4L2_SHORT_EVERY");
  f->twins = env_int("ARLUX_FAKE_V4L2_TWINS"), f->minor = minor;
  f->time_back_at = getenv("ARLUX_FAKE_V4L2_TIME_BACK_AT") ? env_int("ARLUX_FAKE_V4L2_TIME_BACK_AT") : -1;
  f->time_jump_at = getenv("ARLUX_FAKE_V4L2_TIME_JUMP_AT") ? env_int("ARLUX_FAKE_V4L2_TIME_JUMP_AT") : -1;
  if (getenv("ARLUX_FAKE_V4L2_UNPLUG_ONLY") && env_int("ARLUX_FAKE_V4L2_UNPLUG_ONLY") != minor) f->unplug_after = 0;
  f->loop = env_int("ARLUX_FAKE_V4L2_LOOP");
  f->fps = getenv("ARLUX_FAKE_V4L2_FPS") ? atof(getenv("ARLUX_FAKE_V4L2_FPS")) : 0;
  if (f->latency > 6) f->latency = 6;
  if (strcmp(strrchr(f->dir, '/') + 1, "probe") != 0) f->latency = -1; /* the probe stream only */
  if (f->latency >= 0) load_true_exposures(f, dir);
  f->fd = real("/dev/null", O_RDWR);
  devs[minor] = f;
  return f->fd;
}

int close(int fd) {
  static int (*real)(int);
  REAL(real, "close");
  for (int d = 0; d < DEVICES; d++)
    if (devs[d] && devs[d]->fd == fd) {
      for (int i = 0; i < devs[d]->n_bufs; i++) free(devs[d]->mem[i]);
      free(devs[d]->rgb);
      free(devs[d]);
      devs[d] = NULL;
    }
  return real(fd);
}

static int fail(int e) {
  errno = e;
  return -1;
}

/* Bytes per row of the uncompressed formats. */
static int stride_of(const fake *f) { return f->width * (f->fourcc == V4L2_PIX_FMT_YUYV ? 2 : 1) + f->pad; }

static uint8_t clamp8(double v) { return (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v + 0.5); }

/* A recorded JPEG (n bytes in out) as YUYV or GREY rows of stride_of bytes; the frame size. */
static size_t convert(fake *f, uint8_t *out, size_t n) {
  if (!f->rgb) f->rgb = malloc((size_t)f->width * f->height * 3);
  tjhandle tj = tjInitDecompress();
  int ok = tj && f->rgb && tjDecompress2(tj, out, (unsigned long)n, f->rgb, f->width, 0, f->height, TJPF_RGB, 0) == 0;
  if (tj) tjDestroy(tj);
  if (!ok) return 0;
  int stride = stride_of(f);
  for (int y = 0; y < f->height; y++) {
    uint8_t *row = out + (size_t)y * stride;
    memset(row, 0, (size_t)stride);
    for (int x = 0; x < f->width; x++) {
      const uint8_t *p = f->rgb + ((size_t)y * f->width + x) * 3;
      double luma = 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
      if (f->fourcc == V4L2_PIX_FMT_GREY) {
        row[x] = clamp8(luma);
        continue;
      }
      row[2 * x] = clamp8(16 + luma * 219 / 255);
      if (x % 2) continue;
      const uint8_t *q = x + 1 < f->width ? p + 3 : p; /* the pair's chroma from both pixels */
      double r = (p[0] + q[0]) / 2.0, g = (p[1] + q[1]) / 2.0, b = (p[2] + q[2]) / 2.0;
      double yl = 0.299 * r + 0.587 * g + 0.114 * b;
      row[2 * x + 1] = clamp8(128 + (b - yl) / 1.772 * 224 / 255);
      if (x + 1 < f->width) row[2 * x + 3] = clamp8(128 + (r - yl) / 1.402 * 224 / 255);
    }
  }
  return (size_t)stride * f->height;
}

static bool has_frames(const fake *f) { return f->n_files > 0 && (f->loop || f->served < f->n_files); }

static int64_t now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* Nanoseconds until the next frame is ready (0: now; paced by ARLUX_FAKE_V4L2_FPS). */
static int64_t wait_ns(const fake *f) {
  if (f->fps <= 0) return 0;
  int64_t due = f->stream_on_ns + (int64_t)((double)f->served * 1e9 / f->fps), now = now_ns();
  return due > now ? due - now : 0;
}

/* Paced, as a camera: frames that came while every buffer was full are lost (the sequence jumps), so
 * that an application that falls behind sees what it would see with a real driver. */
static void skip_overdue(fake *f) {
  if (f->fps <= 0) return;
  int64_t due = (int64_t)((double)(now_ns() - f->stream_on_ns) * f->fps * 1e-9);
  while (due - f->served > f->n_bufs && (f->loop || f->served + 1 < f->n_files)) {
    if (f->latency >= 0) f->applied_100us[f->served % MAX_FRAMES] = f->exposure_100us;
    else f->next_file++;
    f->served++;
  }
}

/* Fills buffer b with the next frame; a fault when one is due. */
static int dequeue(fake *f, struct v4l2_buffer *b) {
  if (f->unplugged) return fail(ENODEV);
  if (!has_frames(f) || wait_ns(f) > 0) return fail(EAGAIN);
  skip_overdue(f);
  int idx = -1;
  for (int i = 0; i < f->n_bufs; i++)
    if (f->queued[i]) { idx = i; break; }
  if (idx < 0) return fail(EAGAIN);
  int k = ++f->dq_count;
  if (f->unplug_after && k > f->unplug_after) {
    f->unplugged = true;
    return fail(ENODEV);
  }
  if (f->eio_every && k % f->eio_every == 0) return fail(EIO);
  if (f->eio_stuck_at && k >= f->eio_stuck_at && !f->stuck) f->stuck = true, f->eio_stuck_at = 0;
  if (f->stuck) return fail(EIO);
  int file = pick_file(f);
  char path[1200];
  snprintf(path, sizeof path, "%s/%s", f->dir, f->files[file]);
  FILE *in = fopen(path, "rb");
  size_t n = in ? fread(f->mem[idx], 1, BUF_SIZE, in) : 0;
  if (in) fclose(in);
  if (f->fourcc != V4L2_PIX_FMT_MJPEG) n = convert(f, f->mem[idx], n);
  memset(b, 0, sizeof *b);
  b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE, b->memory = V4L2_MEMORY_MMAP, b->index = (uint32_t)idx;
  b->bytesused = (uint32_t)n, b->length = BUF_SIZE, b->sequence = (uint32_t)f->served;
  long long us = 1000000LL + f->served * 33333LL;
  if (f->served == f->time_back_at) us -= 533333; /* 0.5 s before the frame before */
  if (f->time_jump_at >= 0 && f->served >= f->time_jump_at) us += 2000000;
  b->timestamp.tv_sec = (time_t)(us / 1000000), b->timestamp.tv_usec = (suseconds_t)(us % 1000000);
  if (f->badbuf_every && k % f->badbuf_every == 0) b->flags |= V4L2_BUF_FLAG_ERROR;
  if (f->empty_every && k % f->empty_every == 0) b->bytesused = 0;
  if (f->short_every && k % f->short_every == 0) b->bytesused /= 2;
  f->queued[idx] = false;
  f->next_file = f->latency < 0 ? f->next_file + 1 : (file + 1) % f->n_files;
  f->served++;
  return 0;
}

static int handle(fake *f, unsigned long req, void *arg) {
  switch (req) {
  case VIDIOC_QUERYCAP: {
    struct v4l2_capability *c = arg;
    memset(c, 0, sizeof *c);
    snprintf((char *)c->driver, sizeof c->driver, "arlux-fake");
    snprintf((char *)c->card, sizeof c->card, f->minor && !f->twins ? "Fake UVC fisheye" : "Fake UVC camera");
    snprintf((char *)c->bus_info, sizeof c->bus_info, "usb-fake-%d", f->minor + 1);
    c->device_caps = f->meta ? V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING : V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
    c->capabilities = c->device_caps | V4L2_CAP_DEVICE_CAPS;
    return 0;
  }
  case VIDIOC_ENUM_FMT: {
    struct v4l2_fmtdesc *d = arg;
    if (d->index > 0 || f->meta) return fail(EINVAL);
    d->pixelformat = f->fourcc;
    snprintf((char *)d->description, sizeof d->description,
             f->fourcc == V4L2_PIX_FMT_MJPEG ? "Motion-JPEG" : f->fourcc == V4L2_PIX_FMT_YUYV ? "YUYV 4:2:2" : "8-bit Greyscale");
    return 0;
  }
  case VIDIOC_ENUM_FRAMESIZES: {
    struct v4l2_frmsizeenum *z = arg;
    static const int sizes[2][2] = {{640, 480}, {1280, 720}};
    if (z->index > 1) return fail(EINVAL);
    z->type = V4L2_FRMSIZE_TYPE_DISCRETE;
    z->discrete.width = (uint32_t)sizes[z->index][0], z->discrete.height = (uint32_t)sizes[z->index][1];
    return 0;
  }
  case VIDIOC_ENUM_FRAMEINTERVALS: {
    struct v4l2_frmivalenum *v = arg;
    if (v->index > 1) return fail(EINVAL);
    v->type = V4L2_FRMIVAL_TYPE_DISCRETE;
    v->discrete.numerator = 1, v->discrete.denominator = v->index ? 15 : 30;
    return 0;
  }
  case VIDIOC_QUERYCTRL: {
    struct v4l2_queryctrl *q = arg;
    if (q->id == V4L2_CID_EXPOSURE_ABSOLUTE) {
      snprintf((char *)q->name, sizeof q->name, "Exposure Time, Absolute");
      q->type = V4L2_CTRL_TYPE_INTEGER, q->minimum = 3, q->maximum = 2047, q->step = 1, q->default_value = 250;
      return 0;
    }
    if (q->id == V4L2_CID_EXPOSURE_AUTO) {
      snprintf((char *)q->name, sizeof q->name, "Auto Exposure");
      q->type = V4L2_CTRL_TYPE_MENU, q->minimum = 0, q->maximum = 3, q->step = 1, q->default_value = 3;
      return 0;
    }
    return fail(EINVAL);
  }
  case VIDIOC_S_FMT: case VIDIOC_G_FMT: {
    struct v4l2_format *fm = arg;
    if (req == VIDIOC_S_FMT) {
      f->width = f->answer_w ? f->answer_w : (int)fm->fmt.pix.width;
      f->height = f->answer_h ? f->answer_h : (int)fm->fmt.pix.height;
    }
    fm->fmt.pix.width = (uint32_t)f->width, fm->fmt.pix.height = (uint32_t)f->height;
    fm->fmt.pix.pixelformat = f->fourcc;
    bool raw = f->fourcc != V4L2_PIX_FMT_MJPEG;
    fm->fmt.pix.bytesperline = raw ? (uint32_t)stride_of(f) : 0;
    fm->fmt.pix.sizeimage = raw ? (uint32_t)(stride_of(f) * f->height) : BUF_SIZE;
    return 0;
  }
  case VIDIOC_S_PARM: case VIDIOC_G_PARM: {
    struct v4l2_streamparm *p = arg;
    p->parm.capture.timeperframe.numerator = 1, p->parm.capture.timeperframe.denominator = 30;
    return 0;
  }
  case VIDIOC_REQBUFS: {
    struct v4l2_requestbuffers *r = arg;
    f->n_bufs = r->count > BUFS ? BUFS : (int)r->count;
    for (int i = 0; i < f->n_bufs; i++) f->mem[i] = calloc(1, BUF_SIZE);
    r->count = (uint32_t)f->n_bufs;
    return 0;
  }
  case VIDIOC_QUERYBUF: {
    struct v4l2_buffer *b = arg;
    if (b->index >= (uint32_t)f->n_bufs) return fail(EINVAL);
    b->length = BUF_SIZE, b->m.offset = b->index * BUF_SIZE;
    return 0;
  }
  case VIDIOC_QBUF: {
    struct v4l2_buffer *b = arg;
    if (b->index >= (uint32_t)f->n_bufs) return fail(EINVAL);
    f->queued[b->index] = true;
    return 0;
  }
  case VIDIOC_DQBUF: return dequeue(f, arg);
  case VIDIOC_STREAMON:
    if (f->enospc) return fail(ENOSPC);
    f->streaming = true, f->stream_on_ns = now_ns() - (int64_t)((double)f->served * 1e9 / (f->fps > 0 ? f->fps : 1));
    return 0;
  case VIDIOC_STREAMOFF: /* every buffer back to the application; a stuck stream recovers */
    f->streaming = false, f->stuck = false;
    for (int i = 0; i < f->n_bufs; i++) f->queued[i] = false;
    return 0;
  case VIDIOC_S_EXT_CTRLS: case VIDIOC_G_EXT_CTRLS: case VIDIOC_TRY_EXT_CTRLS: {
    if (f->no_ext_ctrls) return fail(ENOTTY);
    struct v4l2_ext_controls *cs = arg;
    for (uint32_t i = 0; i < cs->count; i++) { /* all or nothing, as the kernel checks first */
      uint32_t id = cs->controls[i].id;
      if (id != V4L2_CID_EXPOSURE_ABSOLUTE && id != V4L2_CID_EXPOSURE_AUTO) return cs->error_idx = i, fail(EINVAL);
    }
    for (uint32_t i = 0; i < cs->count; i++) {
      int *slot = cs->controls[i].id == V4L2_CID_EXPOSURE_ABSOLUTE ? &f->exposure_100us : &f->exposure_auto;
      if (req == VIDIOC_S_EXT_CTRLS) *slot = cs->controls[i].value;
      else if (req == VIDIOC_G_EXT_CTRLS) cs->controls[i].value = *slot;
    }
    return 0;
  }
  case VIDIOC_S_CTRL: case VIDIOC_G_CTRL: {
    struct v4l2_control *c = arg;
    int *slot = c->id == V4L2_CID_EXPOSURE_ABSOLUTE ? &f->exposure_100us : c->id == V4L2_CID_EXPOSURE_AUTO ? &f->exposure_auto : NULL;
    if (!slot) return fail(EINVAL);
    if (req == VIDIOC_S_CTRL) *slot = c->value;
    else c->value = *slot;
    return 0;
  }
  default: return fail(ENOTTY);
  }
}

int ioctl(int fd, unsigned long req, ...) {
  static int (*real)(int, unsigned long, ...);
  REAL(real, "ioctl");
  va_list ap;
  va_start(ap, req);
  void *arg = va_arg(ap, void *);
  va_end(ap);
  fake *f = find(fd);
  if (f) return handle(f, req, arg);
  return real(fd, req, arg);
}

void *mmap(void *addr, size_t len, int prot, int flags, int fd, off_t off) {
  static void *(*real)(void *, size_t, int, int, int, off_t);
  REAL(real, "mmap");
  fake *f = find(fd);
  if (f) {
    size_t i = (size_t)off / BUF_SIZE;
    if (i >= (size_t)f->n_bufs || len > BUF_SIZE) {
      errno = EINVAL;
      return MAP_FAILED;
    }
    return f->mem[i];
  }
  return real(addr, len, prot, flags, fd, off);
}

int munmap(void *addr, size_t len) {
  static int (*real)(void *, size_t);
  REAL(real, "munmap");
  for (int d = 0; d < DEVICES; d++)
    for (int i = 0; devs[d] && i < devs[d]->n_bufs; i++)
      if (addr == devs[d]->mem[i]) return 0;
  return real(addr, len);
}

int poll(struct pollfd *fds, nfds_t n, int timeout) {
  static int (*real)(struct pollfd *, nfds_t, int);
  REAL(real, "poll");
  bool any = false;
  for (nfds_t i = 0; i < n; i++) any |= find(fds[i].fd) != NULL;
  if (!any) return real(fds, n, timeout);
  int ready = 0;
  for (nfds_t i = 0; i < n; i++) {
    fake *f = find(fds[i].fd);
    fds[i].revents = 0;
    if (!f) continue;
    if (f->unplugged || (f->unplug_after && f->dq_count >= f->unplug_after)) {
      f->unplugged = true;
      fds[i].revents = POLLERR | POLLHUP; /* at once, as after a real unplug */
    } else if (f->streaming && has_frames(f) && wait_ns(f) == 0) {
      fds[i].revents = POLLIN;
    }
    ready += fds[i].revents != 0;
  }
  if (ready == 0) { /* a stall, or the next frame not yet due */
    if (timeout < 0) timeout = 1000;
    int64_t sleep_ns = (int64_t)timeout * 1000000LL;
    for (nfds_t i = 0; i < n; i++) {
      fake *f = find(fds[i].fd);
      if (f && f->streaming && has_frames(f) && wait_ns(f) < sleep_ns) sleep_ns = wait_ns(f);
    }
    struct timespec ts = {(time_t)(sleep_ns / 1000000000LL), (long)(sleep_ns % 1000000000LL)};
    nanosleep(&ts, NULL);
    if (sleep_ns < (int64_t)timeout * 1000000LL) return poll(fds, n, 0);
  }
  return ready;
}

/* >>the listing of /dev -------------------------------------------------------------------- */

static DIR *dev_listing; /* the open listing of /dev, and how many fake entries it has shown */
static int dev_listing_shown;
static struct dirent fake_entry;

DIR *opendir(const char *name) {
  static DIR *(*real_opendir)(const char *);
  REAL(real_opendir, "opendir");
  DIR *d = real_opendir(name);
  if (d && getenv("ARLUX_FAKE_V4L2_DIR") && strcmp(name, "/dev") == 0) dev_listing = d, dev_listing_shown = 0;
  return d;
}

/* The real entries of /dev without its real video nodes, then the fake's. */
static struct dirent *fake_readdir(DIR *d, struct dirent *(*real)(DIR *)) {
  struct dirent *e;
  while ((e = real(d)) && d == dev_listing && strncmp(e->d_name, "video", 5) == 0) {
  }
  if (e || d != dev_listing || dev_listing_shown == DEVICES) return e;
  memset(&fake_entry, 0, sizeof fake_entry);
  fake_entry.d_type = DT_CHR;
  snprintf(fake_entry.d_name, sizeof fake_entry.d_name, "video%d", dev_listing_shown++);
  return &fake_entry;
}

struct dirent *readdir(DIR *d) {
  static struct dirent *(*real_readdir)(DIR *);
  REAL(real_readdir, "readdir");
  return fake_readdir(d, real_readdir);
}

int closedir(DIR *d) {
  static int (*real_closedir)(DIR *);
  REAL(real_closedir, "closedir");
  if (d == dev_listing) dev_listing = NULL;
  return real_closedir(d);
}
