/* Internal to synth: the world model shared by its files. */
#ifndef AR_SYNTH_INTERNAL_H
#define AR_SYNTH_INTERNAL_H

#include "arsynth.h"
#include "artracking.h"
#include "arlighting.h"

#define SYNTH_MAX_LIGHTS 4
#define SYNTH_ENV_W 512
#define SYNTH_ENV_H 256
/* The Phong specular table over reflection directions in the upper hemisphere. */
#define SPEC_AZ 64
#define SPEC_EL 24

/* A dominant light of the truth: where it is and how bright. */
typedef struct synth_light {
  double dir[3];      /* unit, board frame */
  double solid_angle; /* sr */
  double radiance[3]; /* per channel, session units */
} synth_light;

/* A disc light as drawn into a procedural map. */
typedef struct disc {
  double dir[3], cos_radius, radiance[3];
} disc;

#define DISC_SAMPLES 32
#define LOBE_SAMPLES 256

/* An optional real box standing on the table: axis-aligned in the board frame, matte. */
typedef struct box {
  bool present;
  double min[3], max[3]; /* metres, min[2] = 0 */
  double albedo[3];
} box;

/* The irradiance the box takes from table points nearby (environment without its discs), on a
 * grid, bilinearly interpolated; the discs' share is computed per point. */
typedef struct shadow_grid {
  double origin[2], step; /* metres */
  int nx, ny;
  float *delta; /* nx * ny * 3 */
} shadow_grid;

/* One state of the environment (the lamp off, or on). */
typedef struct env_state {
  ar_image map; /* lat-long RGBF */
  ar_sh sh;     /* order 2 projection of map (board frame) */
  int n_lights;
  synth_light lights[SYNTH_MAX_LIGHTS];
  int n_discs;
  disc discs[SYNTH_MAX_LIGHTS];
  double disc_samples[SYNTH_MAX_LIGHTS][DISC_SAMPLES][3]; /* directions spread over each disc */
  double box_face_irradiance[5][3]; /* +x, -x, +y, -y, +z faces of the box */
  shadow_grid shadow;
  double lobe[LOBE_SAMPLES][3]; /* Phong lobe directions about +z, stratified (cos^n sampling) */
  double lobe_cos_max;          /* cosine of the widest sample's angle from the lobe's axis */
  double table_irradiance[3];      /* E on the table (normal +z) */
  float spec[SPEC_EL][SPEC_AZ][3]; /* Phong specular radiance by reflection direction */
} env_state;

typedef struct environment {
  char kind[32];      /* "sky", "room", "uniform", "file" */
  char source[256];   /* file name for "file" */
  int n_states;       /* 1, or 2 with a light switch */
  double switch_t_s;  /* time from the first frame at which state 1 begins (< 0: never) */
  env_state states[2];
} environment;

typedef struct material {
  double rho_d[3]; /* Phong diffuse albedo per channel */
  double rho_s;    /* Phong specular albedo */
  double n;        /* Phong exponent */
} material;

/* A camera's radiometry: f(X) = 255 * min(1, X / x_sat)^(1 / gamma) per channel, with X = radiance x
 * seconds; noise in electrons, full_well at x_sat. */
typedef struct sensor {
  double x_sat[3];
  double gamma[3];
  double full_well; /* electrons at x_sat */
  double read_noise; /* electrons RMS */
} sensor;

typedef struct world {
  ar_board board;
  box box;
  double paper[4];    /* the printed sheet: min x, min y, max x, max y (metres) */
  double paper_albedo, ink_albedo;
  material table;
  environment env;
  ar_camera scene_cam, probe_cam;
  sensor scene_sensor, probe_sensor;
  ar_pose T_board_probe;
  int64_t scene_exposure_us;
  int n_probe_exposures;
  int64_t probe_exposures_us[8];
  int probe_latency;
  double view_distance; /* for the still trajectories; 0: their own */
  ar_tag_pattern patterns[AR_BOARD_MAX_TAGS];
  bool has_base_tag;          /* a tag (not on the board) on the table under the probe, its x along the probe's */
  ar_board_tag base_tag;
  ar_tag_pattern base_pattern;
} world;

/* environment.c */
int env_build(environment *env, const char *kind, const char *file, double switch_t_s,
              const material *table, const box *bx);
void env_free(environment *env);
/* Bilinear lookup of state s in a board-frame direction (need not be unit). */
void env_lookup(const env_state *st, const double dir[3], double rgb[3]);
/* Phong specular radiance of the table for a reflection direction (unit, z >= 0). */
void env_table_specular(const env_state *st, const double r[3], double rgb[3]);

/* box.c */
/* The entry distance and face (0..4 as box_face_irradiance) of a ray hitting the box. */
bool box_hit(const box *b, const double o[3], const double d[3], double *t, int *face);
/* Face irradiance and the shadow grid of one state; background is the map without discs. */
int box_prepare(env_state *st, const box *b, const ar_image *background, const material *table);
void box_free(env_state *st);
/* Irradiance at table point p (z = 0), with the box's occlusion. */
void box_table_irradiance(const env_state *st, const box *b, const double p[3], double E[3]);
/* The table's specular radiance at p for reflection direction r, with the box in the lobe seen
 * instead of the environment behind it. */
void box_table_specular(const env_state *st, const box *b, const material *m, const double p[3],
                        const double r[3], double spec[3]);

/* sensor.c: radiance x seconds to 8-bit values, with noise from rng when rng != NULL. */
void sensor_expose(const sensor *s, const double radiance[3], double seconds, ar_rng *rng,
                   uint8_t out[3]);
/* Exposure at which channel c outputs exactly value (inverse response). */
double sensor_inverse(const sensor *s, int c, double value);

/* render_scene.c / render_probe.c: radiance images (RGBF) of one frame. */
typedef struct ray_grid ray_grid;
int ray_grid_create(ray_grid **out, const ar_camera *cam);
void ray_grid_destroy(ray_grid *g);
void render_scene(const world *w, const env_state *st, const ray_grid *g, const ar_pose *T_cam_board,
                  ar_image *radiance);
void render_probe(const world *w, const env_state *st, const ray_grid *g, ar_image *radiance);

/* trajectory.c */
typedef enum trajectory { TRAJ_ORBIT, TRAJ_CLOSE_FAR, TRAJ_GRAZING, TRAJ_STATIC, TRAJ_TOPDOWN, TRAJ_CALIBRATION, TRAJ_HIGHLIGHT,
                          TRAJ_HANDHELD } trajectory;
/* frame may be fractional: a time inside a frame's exposure (motion blur) */
int trajectory_pose(trajectory kind, const world *w, double frame, int frames, const double jitter[12],
                    ar_pose *T_cam_board);

/* truth.c: the truth/ folder and the side files (board, calibration). */
struct ar_session_writer;
int truth_write_static(struct ar_session_writer *wr, const world *w, const char *preset,
                       uint64_t seed, bool noiseless);
/* Per-frame truth rows, appended to growing text buffers. */
typedef struct text_buf {
  char *data;
  size_t len, cap;
} text_buf;
int text_printf(text_buf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void truth_scene_row(text_buf *b, int64_t t_ns, uint64_t seq, const ar_pose *T);
void truth_probe_rows(text_buf *frames, text_buf *sh, text_buf *lights, const world *w, int state,
                      int64_t t_ns, uint64_t seq, int64_t exposure_us);
#endif
