/* Shared by the subcommands of the arlux program. */
#ifndef AR_CLI_H
#define AR_CLI_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

enum { EXIT_OK = 0, EXIT_FAILURE_INPUT = 1, EXIT_USAGE = 2 };

typedef struct ar_command {
  const char *name;
  const char *summary; /* one line for `arlux help` */
  const char *usage;   /* the full --help text */
  int (*run)(int argc, char **argv);
} ar_command;

/* Prints "arlux CMD: message" and a one-line hint to stderr; returns EXIT_USAGE. */
int ar_cli_usage_error(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Routes the libraries' messages: the main thread's last error is held and joined to the failure line
 * ar_cli_fail prints ("arlux CMD: what failed: why"), so that a failure is one line. */
void ar_cli_messages_begin(void);
/* Prints "arlux CMD: message" (with the held library error, if any) to stderr; returns EXIT_FAILURE_INPUT. */
int ar_cli_fail(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* True when progress may be shown (stderr is a terminal and not -q). */
bool ar_cli_show_progress(void);
/* Handles -v, -q, -h/--help common to every subcommand: returns -1 when argv[i] is none of them,
 * else 0 (consumed) or 1 (help printed: exit 0). */
int ar_cli_common_flag(const ar_command *cmd, const char *arg);
/* Parses "[--json] [-v] [-q] DIR" for commands that take one session: returns -1 when parsed
 * (then *dir is set), else the exit code to return at once (help printed, or a usage error). */
int ar_cli_session_args(const ar_command *cmd, int argc, char **argv, const char **dir, bool *json);
/* Prints a JSON document on stdout and frees it. */
struct cJSON;
void ar_cli_print_json(struct cJSON *root);
/* "A:B", "A:" or ":B" (frames A..B inclusive, from 0; B -1 where it is left out): 0, or -1 on garbage. */
int ar_cli_parse_frames(const char *s, int *first, int *last);
/* Parses a non-negative integer option value; false on garbage. */
bool ar_cli_parse_int(const char *text, long min, long max, long *out);

struct ar_image;
/* Decodes a PNG (by its signature) or else JPEG image into a new image of the format (an enum
 * ar_pixel_format); the caller frees it. A JPEG the decoder warns about (cut, corrupt) is refused:
 * AR_EDECODE, and ar_cli_decode_reason says why (for the caller's one error line). */
int ar_cli_decode_image(const void *bytes, size_t size, int format, struct ar_image *img);
extern const char *ar_cli_decode_reason;
/* True when DIR holds a session.json. */
bool ar_cli_is_session(const char *dir);
/* -1 when path is a session; else fails for cmd saying what is there instead (nothing, a file, a
 * folder without a manifest) and returns the exit code. */
int ar_cli_require_session(const char *cmd, const char *path);
/* The longest exposure a still may state: an hour (tripod exposures of 30 s and more are ordinary). */
#define AR_CLI_MAX_EXPOSURE_S 3600
/* Exposure seconds: a decimal ("0.004", "32") or a fraction ("1/1024"), finite, > 0, at most an hour. */
bool ar_cli_parse_seconds(const char *text, double *seconds);
/* Reads n "IMAGE:SECONDS" arguments (PNG or JPEG, as 8-bit RGB) into images[] and seconds[]
 * (the ':' in each argument is overwritten). Returns -1 when all are read, else the exit code
 * (the error printed for cmd); the caller frees images[] (zeroed first) either way. */
struct ar_image;
int ar_cli_read_stills(const char *cmd, char **args, int n, struct ar_image *images, double *seconds);

extern bool ar_cli_quiet;

/* >>environment maps: --env MAP [--env-format F] [--env-rotate DEG] [--env-scale K] ------------ */
typedef struct ar_cli_env {
  int format;        /* enum ar_env_format: 0 guessed from the shape */
  double rotate_deg; /* the map turned about the zenith */
  double scale;      /* 0: 1 */
} ar_cli_env;
/* One of --env-format, --env-rotate, --env-scale at argv[*i] (its value consumed): 1; not one of
 * them: 0; a bad value: the usage error's exit code (> 1). */
int ar_cli_env_option(const char *cmd, int argc, char **argv, int *i, ar_cli_env *env);
/* Reads MAP (EXR or Radiance .hdr), checks its shape against its format and returns it as a lat-long
 * map (RGBF), turned and scaled; -1 when read, else the exit code (the failure said for cmd). */
int ar_cli_read_env(const char *cmd, const char *path, const ar_cli_env *env, struct ar_image *latlong);
/* An HDR map's texels that are NaN or Inf (in any channel): a map of nothing else is refused, some
 * are said (they are left out). -1 when usable, else the exit code. */
int ar_cli_check_texels(const char *cmd, const char *path, const struct ar_image *map);
/* --paper-albedo A (0.05..1]: -1 when read into *albedo, else the usage error's exit code. */
int ar_cli_paper_albedo(const char *cmd, const char *text, double *albedo);

/* An output file's name: it ends in ext (a PNG named .jpg would mislead) and its folder exists (checked
 * before the work). -1 when fine, else the usage error's exit code. */
int ar_cli_check_output_name(const char *cmd, const char *option, const char *path, const char *ext, const char *kind);

/* >>pictures (preview.c): --preview FILE.png of the analysis commands -------------------------- */
struct ar_detection;
struct ar_board;
struct ar_camera;
struct ar_board_pose;
struct ar_sh;
struct ar_light;
/* -1 when path ends in .png, else the usage error (exit 2) for cmd. */
int ar_preview_check_name(const char *cmd, const char *path);
/* An RGB8 picture as PNG, atomically (errors name the file). */
int ar_preview_write(const char *path, const struct ar_image *rgb8);
/* The frame in grey, the detected tags (outline, first corner, id), the board's corners reprojected
 * through the pose (magenta circles) and its axes (x red, y green, z blue); out allocated. */
/* The same drawn over an RGB8 picture (pose may be NULL). */
void ar_draw_tags(struct ar_image *rgb8, const struct ar_detection *det, int n, const struct ar_board *board,
                  const struct ar_camera *cam, const struct ar_board_pose *pose);
int ar_preview_tags(const struct ar_image *gray, const struct ar_detection *det, int n, const struct ar_board *board,
                    const struct ar_camera *cam, const struct ar_board_pose *pose, struct ar_image *out);
/* Fused radiance tonemapped, pixels clipped in every exposure red and black in every one blue (mask:
 * ar_hdr_fuse's, may be NULL); out allocated. */
int ar_preview_radiance(const struct ar_image *rgbf, const uint8_t *mask, struct ar_image *out);
/* A lat-long map beside its SH reconstruction (one tonemap for both), the lights circled on the map. */
int ar_preview_environment(const struct ar_image *map, const struct ar_sh *sh, const struct ar_light *lights,
                           int n_lights, struct ar_image *out);
struct ar_calib_views;
struct ar_intrinsics_result;
/* The calibration's views over the image (width x height): the 10 x 10 cells their points reach
 * tinted, each view's points in its colour, and its RMS as a bar along the bottom (dropped: red). */
int ar_preview_intrinsics(const struct ar_calib_views *v, const struct ar_intrinsics_result *r, int width, int height,
                          struct ar_image *out);
/* A 512 x 512 scatter of fitted against observed values with the diagonal. */
int ar_preview_scatter(const double *observed, const double *fitted, int n, const char *title, struct ar_image *out);

int cmd_info(int argc, char **argv);
int cmd_check(int argc, char **argv);
int cmd_synth(int argc, char **argv);
int cmd_sh(int argc, char **argv);
int cmd_lights(int argc, char **argv);
int cmd_bench(int argc, char **argv);
int cmd_track(int argc, char **argv);
int cmd_board(int argc, char **argv);
int cmd_fuse(int argc, char **argv);
int cmd_hdr(int argc, char **argv);
int cmd_record(int argc, char **argv);
int cmd_devices(int argc, char **argv);
int cmd_calib(int argc, char **argv);
int cmd_render(int argc, char **argv);
int cmd_replay(int argc, char **argv);
int cmd_run(int argc, char **argv);
int cmd_import(int argc, char **argv);
int calib_intrinsics(int argc, char **argv); /* arlux calib intrinsics */
int calib_probe(int argc, char **argv);      /* arlux calib probe */
int calib_material(int argc, char **argv);   /* arlux calib material */
int cmd_bench_report(int argc, char **argv); /* arlux bench report */
extern const ar_command ar_cmd_run, ar_cmd_info, ar_cmd_check, ar_cmd_synth, ar_cmd_sh, ar_cmd_lights, ar_cmd_bench,
    ar_cmd_track, ar_cmd_board, ar_cmd_fuse, ar_cmd_hdr, ar_cmd_record, ar_cmd_devices, ar_cmd_calib, ar_cmd_render, ar_cmd_replay, ar_cmd_import;
#endif
