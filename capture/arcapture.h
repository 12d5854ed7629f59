/* arcapture: where frames come from and where they go: the recording format (writer, streaming
 * reader, checker, summary) and the image codecs (MJPEG through TurboJPEG, PNG through libspng).
 * The format is specified in docs/recording-format.md. */
#ifndef ARCAPTURE_H
#define ARCAPTURE_H

#include "arcore.h"

#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

#define AR_SESSION_FORMAT "arlux-session"
#define AR_SESSION_VERSION_MAJOR 1
#define AR_SESSION_VERSION_MINOR 0
#define AR_SESSION_MAX_STREAMS 8
#define AR_PATH_MAX 1024

/* >>stream description ---------------------------------------------------------------------- */

typedef struct ar_stream_info {
  char name[AR_STREAM_NAME_MAX]; /* also the stream's folder */
  char device[256];              /* "/dev/v4l/by-id/..." or "synthetic:scene" */
  int width, height;             /* pixels, as negotiated */
  char pixel_format[8];          /* "MJPG", "YUYV", "GREY", "PNG" */
  double fps;                    /* nominal frame rate */
  char calibration[256];         /* relative to the session, "" for none */
  char index[256];               /* relative to the session: "scene/frames.csv" */
} ar_stream_info;

/* >>problems -------------------------------------------------------------------------------- */

/* One thing wrong with a session, with where it was found. */
typedef struct ar_problem {
  char where[160]; /* "scene/frames.csv:17" or "CLOSED" */
  char what[224];  /* "CRC-32 mismatch (index 8c1f02aa, file 01d2c3b4)" */
} ar_problem;

typedef struct ar_problem_list {
  ar_problem *items; /* owned; freed by ar_problem_list_free */
  int count, capacity;
} ar_problem_list;

void ar_problem_list_free(ar_problem_list *list);
/* Appends a problem (silently dropped only when memory runs out). */
void ar_problem_add(ar_problem_list *list, const char *where, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* >>session writer -------------------------------------------------------------------------- */

typedef struct ar_session_writer ar_session_writer;

typedef struct ar_session_desc {
  const char *dir;      /* created; must not exist or be empty */
  const char *producer; /* "arlux 0.1.0 record ...", may be NULL */
  const char *notes;    /* free-form, may be NULL */
  const char *board;    /* relative path of the board file, may be NULL */
  int64_t created_t_ns; /* recorded in the manifest; 0: now (CLOCK_MONOTONIC) */
  int n_streams;
  ar_stream_info streams[AR_SESSION_MAX_STREAMS]; /* index is filled in by the writer */
} ar_session_desc;

/* Creates the directory, writes the manifest and opens the indexes. Caller closes with
 * ar_session_writer_close, which also frees. */
int ar_session_writer_create(ar_session_writer **out, const ar_session_desc *desc);
/* Writes one frame file ("<n>.<ext>" in the stream folder), then appends its index line and
 * flushes it. On a full disk the partial file is removed and AR_ENOSPC returned; every later call
 * then returns AR_ESTATE. bytes are borrowed for the call. */
int ar_session_writer_frame(ar_session_writer *w, int stream, const ar_frame_meta *meta,
                            const void *bytes, size_t size, const char *ext);
/* Appends an event line (stream may be NULL or ""; detail may contain commas). */
int ar_session_writer_event(ar_session_writer *w, int64_t t_ns, const char *stream,
                            const char *event, const char *detail);
/* Writes a whole side file (calibration, board, truth) atomically; relpath may have folders. */
int ar_session_writer_file(ar_session_writer *w, const char *relpath, const void *bytes,
                           size_t size);
/* The file at from copied in as relpath, byte for byte (from NULL or "": nothing); a failure said. */
int ar_session_writer_copy(ar_session_writer *w, const char *from, const char *relpath);
/* The session directory (borrowed until close). */
const char *ar_session_writer_dir(const ar_session_writer *w);
/* Adds the stop event, writes the CLOSED mark (by rename) and frees w. Returns the first error
 * the writer met (AR_ENOSPC after a full disk) or the error of closing. NULL is a no-op. */
int ar_session_writer_close(ar_session_writer *w, int64_t t_ns, const char *reason);

/* >>session reader -------------------------------------------------------------------------- */

typedef struct ar_session {
  char dir[AR_PATH_MAX];
  int version_major, version_minor;
  char producer[256];
  char board[256];
  char notes[1024];
  int n_streams;
  ar_stream_info streams[AR_SESSION_MAX_STREAMS];
  bool closed; /* the CLOSED mark is present */
} ar_session;

/* Reads and validates the manifest. A newer major version is AR_EVERSION; unknown keys are
 * ignored. Messages name the file and key. */
int ar_session_open(const char *dir, ar_session *session);
/* The stream with that name, or -1. */
int ar_session_find_stream(const ar_session *session, const char *name);

/* A frame as the reader delivers it: bytes borrowed until the next call on the reader. */
typedef struct ar_recorded_frame {
  ar_frame_meta meta;
  char filename[128]; /* relative to the stream folder */
  const uint8_t *bytes;
  size_t size;
  int index_line; /* 1-based line of the index */
} ar_recorded_frame;

typedef struct ar_frame_reader ar_frame_reader;

/* Opens a stream's index for streaming. Caller frees with ar_frame_reader_close. */
int ar_frame_reader_open(ar_frame_reader **out, const ar_session *session, int stream);
/* The next intact frame; damaged lines are skipped and added to the reader's problems.
 * Returns AR_EOF after the last line. with_bytes false skips reading and checking the file. */
int ar_frame_reader_next(ar_frame_reader *r, ar_recorded_frame *frame);
/* Problems met so far (borrowed until close) and counts. */
const ar_problem_list *ar_frame_reader_problems(const ar_frame_reader *r);
int ar_frame_reader_lines(const ar_frame_reader *r); /* index lines seen, header excluded */
void ar_frame_reader_close(ar_frame_reader *r);

/* >>check and summary ----------------------------------------------------------------------- */

/* Everything arlux check verifies: the manifest, every index line and frame, the CLOSED mark,
 * orphan frame files, named side files, events.csv. Problems are appended to out. Returns
 * AR_OK when the session could be examined (problems or not). */
int ar_session_check(const char *dir, ar_problem_list *out);

typedef struct ar_stream_summary {
  ar_stream_info info;
  int frames;              /* readable frames */
  int skipped;             /* index lines skipped as damaged */
  int64_t first_t_ns, last_t_ns;
  double duration_s;       /* last - first */
  double rate_hz;          /* (frames - 1) / duration */
  int64_t exposure_min_us, exposure_max_us;
  int distinct_exposures;  /* different exposure values read back (up to 64 counted) */
  int64_t exposures_us[64];
  int sequence_gaps;       /* places where sequence jumps by more than 1 */
  int64_t frames_missing;  /* frames lost in those gaps */
  int time_gaps;           /* intervals longer than 1.5x the nominal period */
  int64_t bytes;           /* total frame bytes */
  int brackets;            /* distinct bracket ids */
} ar_stream_summary;

typedef struct ar_session_summary {
  ar_session session;
  int n_streams;
  ar_stream_summary streams[AR_SESSION_MAX_STREAMS];
  int events;
} ar_session_summary;

int ar_session_summarize(const char *dir, ar_session_summary *out);

/* A frame of a complete bracket, as the recorder's `bracket` events name it. */
typedef struct ar_bracket_frame {
  int64_t bracket_id;  /* the event's "id N" */
  uint64_t sequence;   /* the driver's */
  int64_t exposure_us; /* known to have taken effect */
} ar_bracket_frame;

/* The frames of the stream's `bracket` events in events.csv (none when there is no such file);
 * *out is malloc'ed (caller frees), *count of them. */
int ar_session_bracket_frames(const char *dir, const char *stream, ar_bracket_frame **out, int *count);

/* >>codecs ---------------------------------------------------------------------------------- */

/* Decodes a JPEG (MJPEG frame) to RGB8 or GRAY8 into a caller image of the right size, or allocates
 * one when img->data is NULL (and frees it again when the decode fails). Fatal errors are
 * AR_EDECODE; warnings (a cut or corrupt stream) set *degraded and still decode
 * (TJFLAG_STOPONWARNING is used for a first pass). */
int ar_jpeg_decode(const void *bytes, size_t size, enum ar_pixel_format format, ar_image *img,
                   bool *degraded);
/* A JPEG's size from its header (TurboJPEG); AR_EDECODE when it is no JPEG. */
int ar_jpeg_header(const void *bytes, size_t size, int *w, int *h);
/* Encodes RGB8 or GRAY8 as a baseline JPEG (4:2:2 like webcams); *out is malloc'ed. */
int ar_jpeg_encode(const ar_image *img, int quality, uint8_t **out, size_t *size);
/* PNG through libspng: 8-bit gray or RGB. */
int ar_png_encode(const ar_image *img, uint8_t **out, size_t *size);
int ar_png_decode(const void *bytes, size_t size, enum ar_pixel_format format, ar_image *img);
/* A frame's size from its header alone, without decoding it: AR_EDECODE when its bytes are not a
 * frame of pixel_format ("MJPG", "PNG"; "YUYV" and "GREY" need width x height x 2 or 1 bytes and
 * take *w, *h as given). */
int ar_frame_header(const char *pixel_format, const void *bytes, size_t size, int *w, int *h);
/* Either: PNG by its signature, JPEG otherwise (*degraded as ar_jpeg_decode sets it). */
int ar_image_decode(const void *bytes, size_t size, enum ar_pixel_format format, ar_image *img, bool *degraded);
/* A camera frame in its pixel format ("MJPG", "PNG", "YUYV", "GREY"; the stream's or the driver's)
 * to RGB8 or GRAY8 (img allocated when img->data is NULL). YUYV (BT.601 limited range, as UVC sends it)
 * and GREY honour the stride (0: size / height, as recorded frames keep the driver's rows) and need
 * stride x height bytes; a compressed frame whose size is not
 * width x height (when given, > 0) is AR_EDECODE: the frame is dropped. */
int ar_frame_decode(const char *pixel_format, int width, int height, size_t stride, const void *bytes, size_t size,
                    enum ar_pixel_format format, ar_image *img, bool *degraded);
/* A V4L2 fourcc as its four letters ("MJPG", "YUYV", "GREY"), the names ar_frame_decode takes. */
const char *ar_fourcc_name(uint32_t fourcc, char out[5]);
/* The extension a recorded frame of that fourcc gets in its stream folder ("jpg", "yuyv", "grey", "raw"). */
const char *ar_fourcc_extension(uint32_t fourcc);

/* >>HDR images ----------------------------------------------------------------------------- */

/* Reads an OpenEXR file into a new RGBF image (caller frees with ar_image_free). Only scanline,
 * single-part files with HALF/FLOAT R, G, B (A ignored), compression NONE, RLE, ZIPS, ZIP, PIZ,
 * DWAA or DWAB, at most 16384 a side; anything else is AR_EFORMAT with a message. */
int ar_exr_read(const char *path, ar_image *rgbf);
/* Writes RGBF or RGBAF as a scanline ZIP EXR of FLOAT (or HALF) channels, atomically (temporary
 * name, rename). Non-finite values are refused with AR_EDOMAIN naming the first one. */
int ar_exr_write(const char *path, const ar_image *img, bool half);
/* Reads a Radiance RGBE .hdr file into a new RGBF image (values divided by its EXPOSURE). */
int ar_hdr_read(const char *path, ar_image *rgbf);
/* By extension: .exr or .hdr. */
int ar_hdr_image_read(const char *path, ar_image *rgbf);

/* >>HDR fusion ------------------------------------------------------------------------------ */

/* A camera's inverse response: for each 8-bit value z and channel, the exposure X (radiance x
 * seconds, in the session's units) that gives z. */
typedef struct ar_response {
  double exposure[3][256]; /* X(z), increasing in z */
} ar_response;

/* The CSV written in a synthetic session's truth/ (and by calibration): "value,r,g,b" rows for
 * values 0..255, '#' comments. Errors name the file and line. */
int ar_response_load(const char *path, ar_response *out);
/* Writes the same CSV (with a '#' comment line from note, which may be NULL); AR_EIO names the file. */
int ar_response_save(const char *path, const ar_response *response, const char *note);
/* A plain gamma curve X = (z / 255)^gamma (for stills with no calibration). */
void ar_response_gamma(ar_response *out, double gamma);

/* What ar_hdr_fuse says of each pixel. */
enum ar_hdr_pixel {
  AR_HDR_VALID = 1,      /* well exposed in at least one image */
  AR_HDR_SATURATED = 2,  /* saturated in every image: a lower bound from the shortest exposure */
  AR_HDR_BLACK = 3,      /* black in every image: the floor of the longest exposure */
  AR_HDR_GHOST = 4,      /* valid, from the reference image alone (the others disagreed: motion) */
};

typedef struct ar_hdr_stats {
  long valid, saturated, black, ghost;
  int reference; /* index of the reference image */
} ar_hdr_stats;

typedef struct ar_hdr_options {
  bool log_domain;      /* Debevec & Malik's weighted mean of log(X / t) with the hat alone, instead
                           of the default weighted mean of X / t with hat x t (inverse variance) */
  double ghost_tolerance; /* relative disagreement with the reference that marks motion; 0: 0.25 */
  bool portable;        /* the plain C kernel even where the processor has AVX2 (same floats) */
} ar_hdr_options;

/* Debevec-Malik merge of n RGB8 images of one size with exposure times (seconds, > 0, distinct;
 * any order), hat weights exactly 0 at 0 and 255 (times t in the default linear domain, since X / t
 * has a variance of about E / t). Writes radiance (RGBF, same size, caller's) and
 * a mask (width x height bytes, ar_hdr_pixel, may be NULL). Never NaN or Inf. No allocation. */
int ar_hdr_fuse(const ar_image *const *images, const double *seconds, int n, const ar_response *response,
                const ar_hdr_options *options, ar_image *radiance, uint8_t *mask, ar_hdr_stats *stats);

#define AR_HDR_MAX_EXPOSURES 32 /* the most images one fusion takes */

/* Whether the images get brighter with their exposure times, as one scene must: returns AR_OK, or
 * AR_EINVAL with *shorter and *longer set to a pair where the longer exposure is darker than the
 * shorter one (mean value lower by more than half a level), or no brighter though 25 % longer while
 * the shorter is neither black nor clipped throughout: swapped or wrong times. */
int ar_hdr_check_order(const ar_image *const *images, const double *seconds, int n, int *shorter, int *longer);

/* How well each image agrees with the fused radiance: for image i, the median over its well-exposed
 * samples (20 < z < 235) of pixels the mask calls valid of X(z) / t_i against the radiance
 * (1: consistent; 4 or 0.25: its exposure time is two stops off). ratio[i] is 0 where image i
 * has fewer than 100 such samples. No allocation (a histogram of log ratios, 0.1 % bins). */
int ar_hdr_consistency(const ar_image *const *images, const double *seconds, int n, const ar_response *response,
                       const ar_image *radiance, const uint8_t *mask, double *ratio);

/* Every probe bracket fused as it completes into buffers sized once: nothing allocated per frame. */
typedef struct ar_hdr_frame {
  int64_t bracket_id, t_ns;       /* t_ns: the bracket's last frame */
  int count;                      /* exposures fused */
  double seconds[AR_HDR_MAX_EXPOSURES];
  const ar_image *radiance;       /* RGBF, borrowed until the next fuse */
  const uint8_t *mask;            /* ar_hdr_pixel per pixel, likewise */
  ar_hdr_stats stats;
  double ms;                      /* the fusion's time */
} ar_hdr_frame;

typedef struct ar_hdr_fuser ar_hdr_fuser;

/* For width x height RGB8 brackets; the response is copied, options may be NULL. */
int ar_hdr_fuser_create(ar_hdr_fuser **out, int width, int height, const ar_response *response,
                        const ar_hdr_options *options);
void ar_hdr_fuser_destroy(ar_hdr_fuser *f);
/* Fuses n images (RGB8, the fuser's size) taken at seconds[] into the fuser's buffers and fills
 * *out (pointers into the fuser). */
int ar_hdr_fuser_fuse(ar_hdr_fuser *f, const ar_image *const *images, const double *seconds, int n,
                      int64_t bracket_id, int64_t t_ns, ar_hdr_frame *out);

/* >>video files in (video_reader_libav.c): for `arlux import` ------------------------------- */

typedef struct ar_video_info {
  int width, height; /* pixels */
  double fps;        /* the stream's average rate; 0 unknown */
  int64_t frames;    /* as the container states it; 0 unknown */
  char codec[32];    /* FFmpeg's decoder name: "h264", "hevc", "mjpeg", "vp9" */
  char container[64];
} ar_video_info;

typedef struct ar_video_reader ar_video_reader;
/* Opens a regular file's best video stream (anything libavformat demuxes and libavcodec decodes);
 * refuses, with a message naming the file, what is not a video FFmpeg can read. Caller closes. */
int ar_video_reader_open(ar_video_reader **out, const char *path);
const ar_video_info *ar_video_reader_info(const ar_video_reader *r);
/* The next frame, in presentation order: 1 with *img (RGB8, borrowed until the next call) and *t_ns
 * (its presentation time from the stream's start; INT64_MIN when the file gives none), 0 at the end,
 * or an AR_E* code (a frame of another size, a damaged stream), logged. */
int ar_video_reader_next(ar_video_reader *r, const ar_image **img, int64_t *t_ns);
void ar_video_reader_close(ar_video_reader *r);

/* >>V4L2 sources ---------------------------------------------------------------------------- */

typedef struct ar_v4l2_desc {
  const char *device; /* "2" (as v4l2-ctl's -d 2: /dev/video2), a path, or a /dev/v4l/by-id name */
  int width, height;  /* asked for; the driver's answer is used */
  uint32_t fourcc;    /* 0: MJPG (two cameras share USB bandwidth) */
  double fps;         /* 0: the driver's */
  int buffers;        /* mmap buffers, 4..8; 0: 4 */
  int timeout_ms;     /* poll timeout; 0: 1000 */
} ar_v4l2_desc;

typedef struct ar_v4l2_format {
  int width, height;
  uint32_t fourcc;
  size_t stride;      /* bytesperline, as the driver set it */
  double fps;
} ar_v4l2_format;

typedef struct ar_v4l2 ar_v4l2;

/* Opens a capture node (metadata nodes are refused by device_caps), negotiates the format and
 * rate (logging what the driver changed), maps the buffers and starts streaming. ENOSPC at
 * STREAMON is AR_EBUSY with a message about USB bandwidth. Caller closes with ar_v4l2_close. */
int ar_v4l2_open(ar_v4l2 **out, const ar_v4l2_desc *desc);
void ar_v4l2_format_of(const ar_v4l2 *v, ar_v4l2_format *out);
/* The next frame: its bytes copied out of the driver's buffer before it is queued again (borrowed
 * until the next call). EAGAIN and EINTR are retried through poll. AR_ETIMEDOUT: no frame within the
 * timeout; AR_ENODEV: the device is gone (no busy loop); AR_EIO: a bad buffer (error flag, empty,
 * longer than the buffer, index out of range) was dropped and re-queued. */
int ar_v4l2_next(ar_v4l2 *v, ar_frame_meta *meta, const uint8_t **bytes, size_t *size);
/* Manual exposure (microseconds, sent in 100 us units; outside the control's range clamped to it with
 * a warning) and its read-back. */
int ar_v4l2_set_exposure(ar_v4l2 *v, int64_t us, int64_t *readback_us);
/* The absolute exposure now (us; in auto mode, what the camera chose, where the driver says).
 * AR_ENOTFOUND when it has no such control. */
int ar_v4l2_get_exposure(ar_v4l2 *v, int64_t *us);
/* STREAMOFF, every buffer queued again, STREAMON (a stalled or erring UVC stream often recovers);
 * why is logged. */
int ar_v4l2_restart(ar_v4l2 *v, const char *why);
/* The manual exposures the device takes (its absolute exposure control's range, in us). AR_ENOTFOUND
 * when it has no such control. */
int ar_v4l2_exposure_range(ar_v4l2 *v, int64_t *min_us, int64_t *max_us);
/* Stops streaming, unmaps, closes. NULL is a no-op. */
void ar_v4l2_close(ar_v4l2 *v);
/* The device's file descriptor (to poll several cameras at once) and path. */
int ar_v4l2_fd(const ar_v4l2 *v);
const char *ar_v4l2_path(const ar_v4l2 *v);
/* The model (QUERYCAP's card) and where it is plugged in (bus_info): two cameras of one model differ
 * only in the bus. */
const char *ar_v4l2_card(const ar_v4l2 *v);
const char *ar_v4l2_bus(const ar_v4l2 *v);
/* A device name as a path: a number N is /dev/videoN (as v4l2-ctl's -d), a bare name one of
 * /dev/v4l/by-id or /dev/v4l/by-path (the first that exists), anything else a path as it is. */
void ar_v4l2_device_path(const char *name, char *out, size_t size);

/* >>exposure bracketing -------------------------------------------------------------------- */

#define AR_BRACKET_MAX 8

typedef struct ar_bracket_desc {
  int count;             /* exposures in a bracket; 0: 3 */
  double stops;          /* spacing in stops; 0: 2 */
  int64_t middle_us;     /* the middle exposure; 0: 2000 */
  int settle_frames;     /* frames discarded after a change; 0: 3 (negative: none) */
  int max_wait_frames;   /* frames after which a held request is known to be in effect (more than any
                            camera's latency, 2 to 6 for UVC); 0: 10 */
  double tolerance;      /* allowed relative error of the measured brightness ratio; 0: 0.25 */
  bool adaptive;         /* use one exposure while it holds the scene (few clipped, few black); else
                            widen the schedule a step at a time (one exposure shorter while the
                            shortest has clipped pixels, one longer while the longest has black
                            ones, up to AR_BRACKET_MAX) and narrow it back when a step is not needed */
  int64_t min_us, max_us; /* the exposures the camera can take; 0: 100 us (one UVC unit), 33333 us */
  int64_t quantum_us;   /* exposures are multiples of it (V4L2: 100 us); 0: 1 us */
  int width, height;     /* the probe's frames (RGB8) */
  const ar_response *response; /* borrowed for the bracketer's life */
} ar_bracket_desc;

/* A complete bracket: frames whose exposure is known to have taken effect. */
typedef struct ar_bracket {
  int64_t id;
  int count;
  double seconds[AR_BRACKET_MAX];
  const ar_image *images[AR_BRACKET_MAX]; /* borrowed until the next call */
  uint64_t sequences[AR_BRACKET_MAX];
  char decision[96];                      /* why this bracket has as many exposures as it has */
} ar_bracket;

typedef struct ar_bracketer ar_bracketer;

/* Caller frees with ar_bracketer_destroy; sample buffers are sized here, none per frame. */
int ar_bracketer_create(ar_bracketer **out, const ar_bracket_desc *desc);
void ar_bracketer_destroy(ar_bracketer *b);
/* The exposure to request from the camera now (microseconds). */
int64_t ar_bracketer_request(const ar_bracketer *b);
/* Feeds one probe frame (RGB8) with its metadata. Returns 1 and fills *out when a bracket
 * completes, 0 otherwise; a sequence gap or a degraded frame discards the bracket under way, and a
 * frame whose brightness does not follow the exposure asked for is waited past (it has not settled). */
int ar_bracketer_feed(ar_bracketer *b, const ar_frame_meta *meta, const ar_image *frame, ar_bracket *out);
/* The detail of a "bracket" event (docs/recording-format.md): "id N: SEQ@US SEQ@US ...". */
void ar_bracket_event_detail(const ar_bracket *b, char *out, size_t size);

/* >>recorded brackets replayed -------------------------------------------------------------- */

typedef struct ar_bracket_replay ar_bracket_replay;

/* The brackets of a session's stream as the recorder's `bracket` events name them (each frame with
 * the exposure known to have taken effect). No such event: AR_ENOTFOUND with a message. */
int ar_bracket_replay_open(ar_bracket_replay **out, const char *dir, const char *stream);
void ar_bracket_replay_close(ar_bracket_replay *r);
void ar_bracket_replay_size(const ar_bracket_replay *r, int *width, int *height);
/* The next complete bracket: 1 with *out (images borrowed until the next call) and its last
 * frame's time, 0 after the last. A bracket with a frame missing or damaged is skipped with a
 * warning and counted. Nothing allocated per frame beyond the reader's. */
int ar_bracket_replay_next(ar_bracket_replay *r, ar_bracket *out, int64_t *t_ns);
int ar_bracket_replay_skipped(const ar_bracket_replay *r);

/* >>frame sources ---------------------------------------------------------------------------- */

/* One interface, two backends: a live V4L2 device or a recording replayed; both hand the same
 * frames (the driver's bytes and the metadata) to the same decode path. */
typedef struct ar_frame_source ar_frame_source;

/* A camera as a source (opened as ar_v4l2_open does). */
int ar_source_open_device(ar_frame_source **out, const ar_v4l2_desc *desc);
/* A session's stream as a source, from frame `first` (0-based among readable frames), paced in
 * real time (the recorded intervals, without catching up after a pause or a jump back) or as fast
 * as possible. */
int ar_source_open_replay(ar_frame_source **out, const char *session_dir, const char *stream, int first,
                          bool real_time);
/* The next frame (bytes borrowed until the next call). AR_EOF at the end of a replay; the device's
 * codes as ar_v4l2_next. */
int ar_source_next(ar_frame_source *s, ar_frame_meta *meta, const uint8_t **bytes, size_t *size);
void ar_source_close(ar_frame_source *s);

/* Of n frame times (ascending), the index nearest to t (the cameras are paired by monotonic time
 * only; driver timestamps are not comparable between cameras). -1 when n is 0. */
int ar_nearest_in_time(const int64_t *times, int n, int64_t t);

/* >>listing devices -------------------------------------------------------------------------- */

#define AR_V4L2_MAX_FORMATS 8
#define AR_V4L2_MAX_SIZES 16
#define AR_V4L2_MAX_RATES 8
#define AR_V4L2_MAX_CONTROLS 4

typedef struct ar_v4l2_size {
  int width, height;
  int n_rates;
  double fps[AR_V4L2_MAX_RATES];
} ar_v4l2_size;

typedef struct ar_v4l2_format_desc {
  uint32_t fourcc;
  char description[32];
  int n_sizes;
  ar_v4l2_size sizes[AR_V4L2_MAX_SIZES];
} ar_v4l2_format_desc;

typedef struct ar_v4l2_control_desc {
  uint32_t id;
  char name[32];
  int64_t minimum, maximum, step, default_value;
} ar_v4l2_control_desc;

typedef struct ar_v4l2_device {
  char path[64], by_id[AR_PATH_MAX], by_path[AR_PATH_MAX];
  char driver[16], card[32], bus[32];
  bool capture; /* a video capture node (not a UVC metadata node) */
  int n_formats;
  ar_v4l2_format_desc formats[AR_V4L2_MAX_FORMATS];
  int n_controls; /* exposure (absolute, auto) and gain, where the device has them */
  ar_v4l2_control_desc controls[AR_V4L2_MAX_CONTROLS];
} ar_v4l2_device;

/* Describes one device (number, path or by-id name): capabilities, formats, sizes, rates, the
 * exposure and gain controls, and its /dev/v4l/by-id and by-path names. */
int ar_v4l2_describe(const char *device, ar_v4l2_device *out);
/* The /dev/videoN nodes present, sorted by N: up to max paths into paths[]. */
int ar_v4l2_nodes(char (*paths)[64], int max, int *count);

/* >>the recorder ---------------------------------------------------------------------------- */

typedef struct ar_record_desc {
  const char *out_dir;
  const char *scene_device;   /* required */
  const char *probe_device;   /* NULL: the scene camera alone */
  int width, height;          /* asked of the scene camera (0: 640 x 480) */
  int probe_width, probe_height; /* asked of the probe (0: 640 x 480) */
  double fps;                 /* 0: the drivers' */
  double duration_s;          /* 0: until stopped */
  int max_frames;             /* scene frames to record; 0: no limit */
  bool bracket;               /* cycle the probe's exposure (ar_bracket_desc defaults) and fuse every
                                 complete bracket (an `hdr` event each) */
  bool adaptive;              /* with bracket: widen and narrow the schedule as the scene needs, within
                                 the probe's exposure range */
  const ar_response *response; /* the probe's, for the brackets' checks and fusion; NULL: gamma 2.2 */
  const char *calib_dir;      /* its board.yaml, scene.yaml, probe.yaml, probe_pose.yaml and
                                 response_*.csv, those there are, copied into the session (the manifest
                                 names the board and each stream's calibration); NULL: none */
  void (*on_hdr)(const ar_hdr_frame *hdr, void *user); /* each fused bracket, as it completes; may be NULL */
  volatile int *stop;         /* set (by a signal handler) to stop cleanly; may be NULL */
  const char *command_line;   /* the producer in the manifest */
  void (*progress)(int scene_frames, int probe_frames, double mb_per_s, void *user);
  void *user;
} ar_record_desc;

typedef struct ar_record_result {
  int frames[2];     /* scene, probe */
  int drops;         /* frames the drivers' sequence numbers say were lost */
  int bad;           /* buffers dropped as bad (EIO, error flag, empty) */
  int brackets;      /* complete probe brackets, each a `bracket` event ("id N: SEQ@US ...") */
  int fused;         /* of them fused (an `hdr` event each) */
  double fuse_ms_max; /* the slowest fusion */
  char reason[160];  /* why it stopped, also in events.csv and CLOSED */
} ar_record_result;

/* Records the cameras into a session, keeping the drivers' bytes. A full disk, an unplug, a stall
 * (no frame for 2 s) or *stop close the session cleanly with the reason. Returns AR_OK when the
 * session was closed cleanly, whatever stopped it. */
int ar_record(const ar_record_desc *desc, ar_record_result *result);

/* >>files ----------------------------------------------------------------------------------- */

/* Reading a whole file: ar_input_read (arcore.h), regular files only. */
/* Writes a whole file atomically (temporary name, fsync, rename). */
int ar_file_write_atomic(const char *path, const void *bytes, size_t size);
/* mkdir -p. */
int ar_mkdirs(const char *path);
/* CRC-32 (zlib). */
uint32_t ar_crc32(const void *bytes, size_t size);

#ifdef __cplusplus
}
#endif
#endif
