/* OpenEXR files through the OpenEXR 3.1 C API (OpenEXRCore). Reading is whitelisted against the
 * library's published CVEs (NOTES.md): scanline, single part, not deep, NONE/RLE/ZIPS/ZIP/PIZ/
 * DWAA/DWAB, HALF or FLOAT R, G, B (A optional), data window at most 16384 a side. OpenEXRCore
 * 3.1 cannot decompress DWAA/DWAB (EXR_ERR_FEATURE_NOT_IMPLEMENTED; openexr issue #1384), so those
 * files, once their header passed the same checks, are decoded by OpenCV's imread (the C++
 * library) through the OpenCV bridge. */
#include "arcapture.h"

#include <fcntl.h>
#include <math.h>
#include <openexr.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define MAX_SIDE 16384

static void quiet_errors(exr_const_context_t ctxt, exr_result_t code, const char *msg) {
  (void)ctxt;
  ar_log(AR_LOG_DEBUG, "OpenEXR: %s: %s", exr_get_error_code_as_string(code), msg);
}

static bool compression_allowed(exr_compression_t c) {
  return c == EXR_COMPRESSION_NONE || c == EXR_COMPRESSION_RLE || c == EXR_COMPRESSION_ZIPS ||
         c == EXR_COMPRESSION_ZIP || c == EXR_COMPRESSION_PIZ || c == EXR_COMPRESSION_DWAA ||
         c == EXR_COMPRESSION_DWAB;
}

/* Checks the part is one we read; fills the size. Messages name the file and what is wrong. */
static int check_header(exr_context_t ctx, const char *path, int *width, int *height) {
  int parts = 0;
  exr_storage_t storage = EXR_STORAGE_SCANLINE;
  exr_compression_t comp;
  exr_attr_box2i_t dw;
  const exr_attr_chlist_t *ch;
  if (exr_get_count(ctx, &parts) || parts != 1) {
    ar_log(AR_LOG_ERROR, "%s: has %d parts; only single-part EXR files are read", path, parts);
    return AR_EFORMAT;
  }
  if (exr_get_storage(ctx, 0, &storage) || storage != EXR_STORAGE_SCANLINE) {
    ar_log(AR_LOG_ERROR, "%s: tiled or deep EXR; only scanline files are read", path);
    return AR_EFORMAT;
  }
  if (exr_get_compression(ctx, 0, &comp) || !compression_allowed(comp)) {
    ar_log(AR_LOG_ERROR, "%s: compression %d is not read (NONE, RLE, ZIPS, ZIP, PIZ, DWAA, DWAB)", path, (int)comp);
    return AR_EFORMAT;
  }
  exr_lineorder_t order = EXR_LINEORDER_LAST_TYPE;
  if (exr_get_lineorder(ctx, 0, &order) || order >= EXR_LINEORDER_LAST_TYPE) {
    ar_log(AR_LOG_ERROR, "%s: line order %d is none of increasing, decreasing, random", path, (int)order);
    return AR_EFORMAT;
  }
  if (exr_get_data_window(ctx, 0, &dw)) return AR_EFORMAT;
  int64_t w = (int64_t)dw.max.x - dw.min.x + 1, h = (int64_t)dw.max.y - dw.min.y + 1;
  if (w < 1 || h < 1 || w > MAX_SIDE || h > MAX_SIDE) {
    ar_log(AR_LOG_ERROR, "%s: data window %lldx%lld is empty or larger than %d a side", path,
           (long long)w, (long long)h, MAX_SIDE);
    return AR_EFORMAT;
  }
  if (exr_get_channels(ctx, 0, &ch)) return AR_EFORMAT;
  static const char *const needed[3] = {"R", "G", "B"};
  for (int c = 0; c < 3; c++) {
    bool found = false;
    for (int i = 0; i < ch->num_channels; i++) {
      const exr_attr_chlist_entry_t *e = &ch->entries[i];
      if (strcmp(e->name.str, needed[c]) != 0) continue;
      found = (e->pixel_type == EXR_PIXEL_HALF || e->pixel_type == EXR_PIXEL_FLOAT) &&
              e->x_sampling == 1 && e->y_sampling == 1;
    }
    if (!found) {
      ar_log(AR_LOG_ERROR, "%s: channel %s is missing, subsampled, or not HALF/FLOAT", path, needed[c]);
      return AR_EFORMAT;
    }
  }
  *width = (int)w, *height = (int)h;
  return AR_OK;
}

/* Points the decoder's R, G, B channels at rows of the output image (other channels skipped). */
static void aim_channels(exr_decode_pipeline_t *dec, ar_image *img, int row) {
  for (int i = 0; i < dec->channel_count; i++) {
    exr_coding_channel_info_t *c = &dec->channels[i];
    int k = strcmp(c->channel_name, "R") == 0 ? 0 : strcmp(c->channel_name, "G") == 0 ? 1
          : strcmp(c->channel_name, "B") == 0 ? 2 : -1;
    if (k < 0) {
      c->decode_to_ptr = NULL;
      continue;
    }
    c->decode_to_ptr = (uint8_t *)ar_image_at(img, 0, row) + k * sizeof(float);
    c->user_pixel_stride = 3 * sizeof(float);
    c->user_line_stride = (int32_t)img->stride;
    c->user_data_type = EXR_PIXEL_FLOAT;
    c->user_bytes_per_element = sizeof(float);
  }
}

static int read_pixels(exr_context_t ctx, ar_image *img, const char *path) {
  exr_attr_box2i_t dw;
  int32_t lines;
  exr_get_data_window(ctx, 0, &dw);
  if (exr_get_scanlines_per_chunk(ctx, 0, &lines) || lines < 1) return AR_EFORMAT;
  exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
  int rc = AR_OK;
  bool started = false;
  for (int y = dw.min.y; y <= dw.max.y && !rc; y += lines) {
    exr_chunk_info_t chunk;
    exr_result_t r = exr_read_scanline_chunk_info(ctx, 0, y, &chunk);
    if (!r) r = started ? exr_decoding_update(ctx, 0, &chunk, &dec) : exr_decoding_initialize(ctx, 0, &chunk, &dec);
    if (!r) {
      started = true;
      aim_channels(&dec, img, chunk.start_y - dw.min.y);
      r = exr_decoding_choose_default_routines(ctx, 0, &dec);
    }
    if (!r) r = exr_decoding_run(ctx, 0, &dec);
    if (r) {
      ar_log(AR_LOG_ERROR, "%s: scanlines from %d cannot be decoded: %s", path, y, exr_get_error_code_as_string(r));
      rc = AR_EFORMAT;
    }
  }
  if (started) exr_decoding_destroy(ctx, &dec);
  return rc;
}

/* The header's attributes as the file's bytes declare them (name, type, size, value; an empty name
 * ends it): true when every size is >= 0 and lies within the file. OpenCV's reader (OpenEXR's C++
 * library) allocates an attribute's declared size before it reads it, so a 2 KB file can make it ask for
 * gigabytes (found by fuzz_exr); it only sees files that pass this. */
#define MAX_HEADER_BYTES (1u << 20)
#define MAX_ATTRIBUTES 256

/* The header's attributes walked as the file holds them (name, type, size, value; a 0 byte ends
 * it): NULL when each fits in the file and none is given twice (OpenEXR keeps one of two data
 * windows without a word), else why not. */
static const char *header_problem(const char *path, char *why, size_t why_size) {
  FILE *f;
  if (ar_input_open(path, 0, &f)) return "cannot be read";
  uint8_t *b = malloc(MAX_HEADER_BYTES);
  size_t n = b ? fread(b, 1, MAX_HEADER_BYTES, f) : 0;
  fclose(f);
  const uint8_t *names[MAX_ATTRIBUTES];
  int count = 0;
  static const uint8_t magic[4] = {0x76, 0x2f, 0x31, 0x01};
  const char *problem = n < 8 || memcmp(b, magic, 4) != 0 ? "no OpenEXR magic number" : "its header is cut";
  for (size_t at = 8; b && n >= 8 && memcmp(b, magic, 4) == 0 && at < n;) { /* after the magic number and the version */
    if (b[at] == 0) {
      problem = NULL;
      break;
    }
    const uint8_t *name_end = memchr(b + at, 0, n - at);
    size_t type_at = name_end ? (size_t)(name_end - b) + 1 : n;
    const uint8_t *type_end = type_at < n ? memchr(b + type_at, 0, n - type_at) : NULL;
    size_t size_at = type_end ? (size_t)(type_end - b) + 1 : n;
    if (size_at + 4 > n) break;
    int32_t size = (int32_t)((uint32_t)b[size_at] | (uint32_t)b[size_at + 1] << 8 | (uint32_t)b[size_at + 2] << 16 |
                             (uint32_t)b[size_at + 3] << 24);
    if (size < 0 || (size_t)size > n - size_at - 4) {
      problem = n == MAX_HEADER_BYTES ? "its header is longer than 1 MB"
                                      : "an attribute of its header declares more bytes than the file holds";
      break;
    }
    for (int k = 0; k < count; k++)
      if (strcmp((const char *)names[k], (const char *)b + at) == 0) {
        snprintf(why, why_size, "its header gives attribute '%.64s' twice", (const char *)b + at);
        free(b);
        return why;
      }
    const uint8_t *value = b + size_at + 4;
    if (strcmp((const char *)b + at, "lineOrder") == 0 && (size != 1 || value[0] > EXR_LINEORDER_RANDOM_Y)) {
      snprintf(why, why_size, "line order %d is none of increasing, decreasing, random", size == 1 ? value[0] : -1);
      free(b);
      return why; /* OpenEXR would read it as increasing, with a message nobody sees */
    }
    if (count < MAX_ATTRIBUTES) names[count++] = b + at;
    at = size_at + 4 + (size_t)size;
  }
  free(b);
  return problem;
}

int ar_exr_read(const char *path, ar_image *img) {
  memset(img, 0, sizeof *img);
  exr_context_t ctx;
  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  init.error_handler_fn = quiet_errors;
  init.max_image_width = init.max_image_height = MAX_SIDE;
  int checked = ar_input_require(path); /* a FIFO would block OpenEXR's open */
  if (checked) return checked;
  char why[128];
  const char *problem = header_problem(path, why, sizeof why);
  if (problem) {
    ar_log(AR_LOG_ERROR, "%s: not a readable EXR file: %s", path, problem);
    return AR_EFORMAT;
  }
  exr_result_t r = exr_start_read(&ctx, path, &init);
  if (r) {
    ar_log(AR_LOG_ERROR, "%s: not a readable EXR file: %s", path, exr_get_error_code_as_string(r));
    return AR_EFORMAT;
  }
  int w, h, rc = check_header(ctx, path, &w, &h);
  exr_compression_t comp = EXR_COMPRESSION_NONE;
  exr_get_compression(ctx, 0, &comp);
  bool dwa = comp == EXR_COMPRESSION_DWAA || comp == EXR_COMPRESSION_DWAB;
  if (!rc && !dwa) rc = ar_image_alloc(img, AR_PIX_RGBF, w, h);
  if (!rc && !dwa) rc = read_pixels(ctx, img, path);
  exr_finish(&ctx);
  if (!rc && dwa) {
    rc = ar_cv_read_float_image(path, img);
    if (!rc && (img->width != w || img->height != h)) rc = AR_EFORMAT;
  }
  if (rc) ar_image_free(img);
  return rc;
}

/* Non-finite values are refused (a documented policy: the caller decides what they mean). */
static int check_finite(const ar_image *img, const char *path) {
  int channels = img->format == AR_PIX_RGBF ? 3 : 4;
  for (int y = 0; y < img->height; y++) {
    const float *row = ar_image_at(img, 0, y);
    for (int i = 0; i < img->width * channels; i++)
      if (!isfinite(row[i])) {
        ar_log(AR_LOG_ERROR, "%s: not written: pixel (%d, %d) channel %d is %g", path, i / channels, y,
               i % channels, row[i]);
        return AR_EDOMAIN;
      }
  }
  return AR_OK;
}

static int write_pixels(exr_context_t ctx, const ar_image *img, int channels) {
  int32_t lines;
  if (exr_get_scanlines_per_chunk(ctx, 0, &lines) || lines < 1) return AR_EIO;
  exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
  bool started = false;
  int rc = AR_OK;
  for (int y = 0; y < img->height && !rc; y += lines) {
    exr_chunk_info_t chunk;
    exr_result_t r = exr_write_scanline_chunk_info(ctx, 0, y, &chunk);
    if (!r) r = started ? exr_encoding_update(ctx, 0, &chunk, &enc) : exr_encoding_initialize(ctx, 0, &chunk, &enc);
    if (!r) {
      started = true;
      for (int i = 0; i < enc.channel_count; i++) {
        exr_coding_channel_info_t *c = &enc.channels[i];
        const char *name = c->channel_name;
        int k = name[0] == 'R' ? 0 : name[0] == 'G' ? 1 : name[0] == 'B' ? 2 : 3;
        c->encode_from_ptr = (const uint8_t *)ar_image_at(img, 0, y) + k * sizeof(float);
        c->user_pixel_stride = channels * (int32_t)sizeof(float);
        c->user_line_stride = (int32_t)img->stride;
        c->user_data_type = EXR_PIXEL_FLOAT;
        c->user_bytes_per_element = sizeof(float);
      }
      r = exr_encoding_choose_default_routines(ctx, 0, &enc);
    }
    if (!r) r = exr_encoding_run(ctx, 0, &enc);
    if (r) rc = AR_EIO;
  }
  if (started) exr_encoding_destroy(ctx, &enc);
  return rc;
}

int ar_exr_write(const char *path, const ar_image *img, bool half) {
  if (!img || (img->format != AR_PIX_RGBF && img->format != AR_PIX_RGBAF)) return AR_EINVAL;
  int rc = check_finite(img, path), channels = img->format == AR_PIX_RGBF ? 3 : 4;
  if (rc) return rc;
  char tmp[AR_PATH_MAX + 8];
  if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp) return AR_ERANGE;
  exr_context_t ctx;
  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  init.error_handler_fn = quiet_errors;
  if (exr_start_write(&ctx, tmp, EXR_WRITE_FILE_DIRECTLY, &init)) {
    ar_log(AR_LOG_ERROR, "%s: cannot be created", tmp);
    return AR_EIO;
  }
  int part;
  exr_pixel_type_t type = half ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;
  exr_result_t r = exr_add_part(ctx, "rgb", EXR_STORAGE_SCANLINE, &part);
  if (!r) r = exr_initialize_required_attr_simple(ctx, part, img->width, img->height, EXR_COMPRESSION_ZIP);
  static const char *const names[4] = {"A", "B", "G", "R"}; /* EXR keeps channels sorted */
  for (int i = channels == 4 ? 0 : 1; !r && i < 4; i++)
    r = exr_add_channel(ctx, part, names[i], type, EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1);
  if (!r) r = exr_write_header(ctx);
  rc = r ? AR_EIO : write_pixels(ctx, img, channels);
  if (exr_finish(&ctx) && !rc) rc = AR_EIO;
  int fd = rc ? -1 : open(tmp, O_RDONLY | O_CLOEXEC);
  if (!rc && (fd < 0 || fsync(fd) != 0)) rc = AR_EIO; /* on disk before it takes the name */
  if (fd >= 0) close(fd);
  if (!rc && rename(tmp, path) != 0) rc = AR_EIO;
  if (rc) {
    unlink(tmp);
    ar_log(AR_LOG_ERROR, "%s: could not be written", path);
  }
  return rc;
}
