/* The composite as a video a user can open: H.264 (libx264 through libavcodec) in MP4
 * (libavformat), frames converted to YUV 4:2:0 by libswscale, at the frames' own timestamps. */
#include "arpipeline.h"

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
#include <math.h>
#include <string.h>

struct ar_video_writer {
  AVFormatContext *format;
  AVCodecContext *codec;
  AVStream *stream;
  struct SwsContext *sws;
  AVFrame *frame;
  AVPacket *packet;
  int width, height;
  int64_t last_us;
  int error;
};

static int av_fail(const char *what, const char *path, int err) {
  char msg[AV_ERROR_MAX_STRING_SIZE] = "";
  av_strerror(err, msg, sizeof msg);
  ar_log(AR_LOG_ERROR, "%s: %s: %s", path, what, msg);
  return AR_EIO;
}

/* Sends a frame (NULL: flush) and writes every packet the encoder hands back. */
static int drain(ar_video_writer *v, AVFrame *frame) {
  int err = avcodec_send_frame(v->codec, frame);
  if (err < 0) return av_fail("the encoder refused a frame", v->format->url, err);
  for (;;) {
    err = avcodec_receive_packet(v->codec, v->packet);
    if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return AR_OK;
    if (err < 0) return av_fail("encoding failed", v->format->url, err);
    av_packet_rescale_ts(v->packet, v->codec->time_base, v->stream->time_base);
    v->packet->stream_index = v->stream->index;
    err = av_interleaved_write_frame(v->format, v->packet);
    if (err < 0) return av_fail("cannot be written", v->format->url, err);
  }
}

static int open_codec(ar_video_writer *v, const char *path, double fps) {
  const AVCodec *c = avcodec_find_encoder_by_name("libx264");
  if (!c) c = avcodec_find_encoder(AV_CODEC_ID_H264);
  if (!c) {
    ar_log(AR_LOG_ERROR, "%s: this libavcodec has no H.264 encoder", path);
    return AR_ENOTFOUND;
  }
  v->codec = avcodec_alloc_context3(c);
  if (!v->codec) return AR_ENOMEM;
  v->codec->width = v->width, v->codec->height = v->height;
  v->codec->pix_fmt = AV_PIX_FMT_YUV420P;
  v->codec->time_base = (AVRational){1, 1000000};
  v->codec->framerate = (AVRational){(int)lround(fps * 1000), 1000};
  v->codec->gop_size = (int)fmax(1, lround(fps));
  v->codec->thread_count = 1; /* one thread: the same bytes every time */
  v->codec->flags |= AV_CODEC_FLAG_BITEXACT; /* no encoder version or options in the stream */
  if (v->format->oformat->flags & AVFMT_GLOBALHEADER) v->codec->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  av_opt_set(v->codec->priv_data, "preset", "veryfast", 0);
  av_opt_set(v->codec->priv_data, "crf", "18", 0);
  int err = avcodec_open2(v->codec, c, NULL);
  if (err < 0) return av_fail("the H.264 encoder cannot be opened", path, err);
  return AR_OK;
}

int ar_video_open(ar_video_writer **out, const char *path, int width, int height, double fps) {
  *out = NULL;
  if (width < 2 || height < 2 || !(fps > 0)) return AR_EINVAL;
  ar_video_writer *v = calloc(1, sizeof *v);
  if (!v) return AR_ENOMEM;
  v->width = width & ~1, v->height = height & ~1, v->last_us = -1;
  av_log_set_level(AV_LOG_ERROR); /* the encoder's statistics are not ours to print */
  int err = avformat_alloc_output_context2(&v->format, NULL, "mp4", path);
  int rc = err < 0 ? av_fail("no MP4 muxer", path, err) : open_codec(v, path, fps);
  if (!rc) {
    v->stream = avformat_new_stream(v->format, NULL);
    rc = v->stream ? AR_OK : AR_ENOMEM;
  }
  if (!rc) {
    v->stream->time_base = v->codec->time_base;
    err = avcodec_parameters_from_context(v->stream->codecpar, v->codec);
    if (err >= 0) err = avio_open(&v->format->pb, path, AVIO_FLAG_WRITE);
    if (err >= 0) {
      AVDictionary *opts = NULL;
      av_dict_set(&opts, "fflags", "+bitexact", 0); /* no encoder version or time in the file */
      v->format->flags |= AVFMT_FLAG_BITEXACT;
      err = avformat_write_header(v->format, &opts);
      av_dict_free(&opts);
    }
    if (err < 0) rc = av_fail("cannot be opened for writing", path, err);
  }
  if (!rc) {
    v->frame = av_frame_alloc(), v->packet = av_packet_alloc();
    v->sws = sws_getContext(v->width, v->height, AV_PIX_FMT_RGB24, v->width, v->height, AV_PIX_FMT_YUV420P,
                            SWS_BICUBIC | SWS_ACCURATE_RND | SWS_BITEXACT, NULL, NULL, NULL);
    rc = v->frame && v->packet && v->sws ? AR_OK : AR_ENOMEM;
  }
  if (!rc) {
    v->frame->format = AV_PIX_FMT_YUV420P, v->frame->width = v->width, v->frame->height = v->height;
    err = av_frame_get_buffer(v->frame, 0);
    if (err < 0) rc = av_fail("no frame buffer", path, err);
    for (int p = 0; !rc && p < 3; p++) /* the rows' padding too: the encoder never sees stale bytes */
      memset(v->frame->data[p], 0, (size_t)v->frame->linesize[p] * (size_t)(p ? (v->height + 1) / 2 : v->height));
  }
  if (rc) {
    v->error = rc;
    ar_video_close(v);
    return rc;
  }
  *out = v;
  return AR_OK;
}

int ar_video_frame(ar_video_writer *v, const ar_image *rgb, int64_t t_us) {
  if (v->error) return v->error;
  if (rgb->format != AR_PIX_RGB8 || rgb->width < v->width || rgb->height < v->height) return AR_EINVAL;
  if (t_us <= v->last_us) t_us = v->last_us + 1; /* timestamps must increase */
  int err = av_frame_make_writable(v->frame);
  if (err < 0) return v->error = av_fail("frame not writable", v->format->url, err);
  const uint8_t *src[1] = {rgb->data};
  int stride[1] = {(int)rgb->stride};
  sws_scale(v->sws, src, stride, 0, v->height, v->frame->data, v->frame->linesize);
  v->frame->pts = t_us;
  v->last_us = t_us;
  int rc = drain(v, v->frame);
  if (rc) v->error = rc;
  return rc;
}

int ar_video_close(ar_video_writer *v) {
  if (!v) return AR_OK;
  int rc = v->error;
  if (v->codec && v->format && v->format->pb && !rc) rc = drain(v, NULL);
  if (v->format && v->format->pb) {
    if (!v->error) {
      int err = av_write_trailer(v->format);
      if (err < 0 && !rc) rc = av_fail("its index cannot be written", v->format->url, err);
    }
    avio_closep(&v->format->pb);
  }
  sws_freeContext(v->sws);
  av_frame_free(&v->frame);
  av_packet_free(&v->packet);
  avcodec_free_context(&v->codec);
  avformat_free_context(v->format);
  free(v);
  return rc;
}
