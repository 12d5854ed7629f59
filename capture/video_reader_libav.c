/* Video files in: the best video stream of whatever FFmpeg's libavformat demuxes and libavcodec
 * decodes (phone MP4/MOV with H.264 or HEVC, MKV, WebM, MJPEG AVI), each frame turned into RGB8 by
 * libswscale, with its presentation time. For `arlux import`. */
#include "arcapture.h"

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
#include <stdlib.h>
#include <string.h>

struct ar_video_reader {
  AVFormatContext *format;
  AVCodecContext *codec;
  AVPacket *packet;
  AVFrame *frame;
  struct SwsContext *scale;
  int stream;
  bool draining, ended;
  ar_video_info info;
  ar_image rgb;
  char path[AR_PATH_MAX];
};

void ar_video_reader_close(ar_video_reader *r) {
  if (!r) return;
  sws_freeContext(r->scale);
  av_frame_free(&r->frame);
  av_packet_free(&r->packet);
  avcodec_free_context(&r->codec);
  avformat_close_input(&r->format);
  ar_image_free(&r->rgb);
  free(r);
}

static double rate_of(AVRational q) { return q.num > 0 && q.den > 0 ? av_q2d(q) : 0; }

static int open_decoder(ar_video_reader *r) {
  const AVCodec *decoder = NULL;
  r->stream = av_find_best_stream(r->format, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
  if (r->stream < 0 || !decoder) {
    ar_log(AR_LOG_ERROR, "%s: %s", r->path, r->stream == AVERROR_DECODER_NOT_FOUND ? "no decoder for its video stream"
                                                                                     : "holds no video stream");
    return AR_EFORMAT;
  }
  AVStream *s = r->format->streams[r->stream];
  r->codec = avcodec_alloc_context3(decoder);
  if (!r->codec || avcodec_parameters_to_context(r->codec, s->codecpar) < 0) return AR_ENOMEM;
  r->codec->thread_count = 1; /* the same frames every time */
  if (avcodec_open2(r->codec, decoder, NULL) < 0) {
    ar_log(AR_LOG_ERROR, "%s: its %s video cannot be decoded here", r->path, decoder->name);
    return AR_EFORMAT;
  }
  r->info.width = r->codec->width, r->info.height = r->codec->height;
  r->info.fps = rate_of(s->avg_frame_rate) > 0 ? rate_of(s->avg_frame_rate) : rate_of(s->r_frame_rate);
  r->info.frames = s->nb_frames > 0 ? s->nb_frames : 0;
  snprintf(r->info.codec, sizeof r->info.codec, "%s", decoder->name);
  snprintf(r->info.container, sizeof r->info.container, "%s", r->format->iformat->name);
  if (r->info.width < 1 || r->info.height < 1 || r->info.width > AR_CAMERA_MAX_SIDE || r->info.height > AR_CAMERA_MAX_SIDE) {
    ar_log(AR_LOG_ERROR, "%s: a video of %dx%d pixels", r->path, r->info.width, r->info.height);
    return AR_EFORMAT;
  }
  return AR_OK;
}

int ar_video_reader_open(ar_video_reader **out, const char *path) {
  *out = NULL;
  FILE *probe; /* a regular file, not a FIFO or a device: the same refusal as every input */
  int rc = ar_input_open(path, 0, &probe);
  if (rc) return rc;
  fclose(probe);
  ar_video_reader *r = calloc(1, sizeof *r);
  if (!r) return AR_ENOMEM;
  snprintf(r->path, sizeof r->path, "%s", path);
  av_log_set_level(AV_LOG_QUIET); /* our messages name the file; FFmpeg's own would be noise */
  if (avformat_open_input(&r->format, path, NULL, NULL) < 0 || avformat_find_stream_info(r->format, NULL) < 0) {
    ar_log(AR_LOG_ERROR, "%s: not a video file FFmpeg can read", path);
    ar_video_reader_close(r);
    return AR_EFORMAT;
  }
  rc = open_decoder(r);
  if (!rc) {
    r->packet = av_packet_alloc(), r->frame = av_frame_alloc();
    rc = r->packet && r->frame ? ar_image_alloc(&r->rgb, AR_PIX_RGB8, r->info.width, r->info.height) : AR_ENOMEM;
  }
  if (rc) {
    ar_video_reader_close(r);
    return rc;
  }
  *out = r;
  return AR_OK;
}

const ar_video_info *ar_video_reader_info(const ar_video_reader *r) { return &r->info; }

/* The decoded frame into r->rgb; refuses a frame of another size than the first. */
static int convert(ar_video_reader *r) {
  AVFrame *f = r->frame;
  if (f->width != r->info.width || f->height != r->info.height) {
    ar_log(AR_LOG_ERROR, "%s: a frame of %dx%d pixels in a %dx%d video", r->path, f->width, f->height, r->info.width,
           r->info.height);
    return AR_EFORMAT;
  }
  r->scale = sws_getCachedContext(r->scale, f->width, f->height, f->format, f->width, f->height, AV_PIX_FMT_RGB24,
                                  SWS_BICUBIC | SWS_ACCURATE_RND | SWS_FULL_CHR_H_INT, NULL, NULL, NULL);
  if (!r->scale) return AR_ENOMEM;
  uint8_t *dst[4] = {r->rgb.data};
  int dst_stride[4] = {(int)r->rgb.stride};
  sws_scale(r->scale, (const uint8_t *const *)f->data, f->linesize, 0, f->height, dst, dst_stride);
  return AR_OK;
}

/* The frame's presentation time in ns from the stream's start (its best effort timestamp). */
static int64_t pts_ns(const ar_video_reader *r) {
  AVStream *s = r->format->streams[r->stream];
  int64_t pts = r->frame->best_effort_timestamp;
  if (pts == AV_NOPTS_VALUE) return INT64_MIN;
  int64_t start = s->start_time != AV_NOPTS_VALUE ? s->start_time : 0;
  return av_rescale_q(pts - start, s->time_base, (AVRational){1, 1000000000});
}

int ar_video_reader_next(ar_video_reader *r, const ar_image **img, int64_t *t_ns) {
  *img = NULL, *t_ns = 0;
  while (!r->ended) {
    int got = avcodec_receive_frame(r->codec, r->frame);
    if (got == 0) {
      int rc = convert(r);
      if (rc) return rc;
      *img = &r->rgb, *t_ns = pts_ns(r);
      return 1;
    }
    if (got == AVERROR_EOF) break;
    if (got != AVERROR(EAGAIN)) {
      ar_log(AR_LOG_ERROR, "%s: a frame cannot be decoded", r->path);
      return AR_EDECODE;
    }
    if (r->draining) break;
    int read = av_read_frame(r->format, r->packet);
    if (read < 0) { /* the end: flush what the decoder holds */
      r->draining = true;
      avcodec_send_packet(r->codec, NULL);
      continue;
    }
    int sent = r->packet->stream_index == r->stream ? avcodec_send_packet(r->codec, r->packet) : 0;
    av_packet_unref(r->packet);
    if (sent < 0 && sent != AVERROR(EAGAIN)) {
      ar_log(AR_LOG_ERROR, "%s: a damaged packet in its video stream", r->path);
      return AR_EDECODE;
    }
  }
  r->ended = true;
  return 0;
}
