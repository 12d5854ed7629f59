/* Inside arcalib's material estimation: the problem's tables and what the fit shares with the model. */
#ifndef MATERIAL_INTERNAL_H
#define MATERIAL_INTERNAL_H

#include "arcalib.h"

#define MATERIAL_N_GRID 160   /* S_n tabulated at these many n, evenly in ln n over the bounds */
#define MATERIAL_BINS 256     /* the lobe on MATERIAL_BINS + 1 nodes of sqrt(1 - cos gamma): 0.3 degrees apart near the mirror */
#define AMBIENT_W 128         /* the ambient SH sampled on this lat-long grid (2.8 degrees) */
#define AMBIENT_H 64
#define DISC_SAMPLES 64       /* directions over each light's disc */
/* rho_s and n count as determined only where the lobe cuts the diffuse-only model's RMS residual by
 * this factor at least (a highlight in the samples) */
#define MATERIAL_HIGHLIGHT_GAIN 1.5

/* Light as weighted directions: power = radiance x solid angle per direction (board frame). */
typedef struct material_light {
  int n, cap;
  double (*dir)[3];
  double (*power)[3];
} material_light;

struct ar_material_problem {
  int n;
  ar_material_sample *samples;
  double (*diffuse)[3];  /* E / pi per sample */
  double *S;             /* per sample, per grid n, per channel: S_n */
  double *lobe_table;    /* per bin, per grid n: (n + 2) / (2 pi) cos^n of the bin's centre */
  double scale;          /* the mean measured radiance: residuals are relative to it */
  long evaluations;
};

int material_light_build(material_light *L, const ar_render_lighting *l);
void material_light_free(material_light *L);
double material_grid_x(int k);
/* The model's radiance summed direction by direction (no tables). */
void material_exact(const material_light *L, const ar_material_sample *s, const ar_material *m, double rgb[3]);
void material_specular(const ar_material_problem *p, int i, double x, double S[3], double dS[3]);
void material_project(double x[AR_MATERIAL_PARAMS]);
double material_cost_unprojected(const ar_material_problem *p, const double y[AR_MATERIAL_PARAMS]);
double material_normal_equations(const ar_material_problem *p, const double y[AR_MATERIAL_PARAMS],
                                 double H[AR_MATERIAL_PARAMS][AR_MATERIAL_PARAMS], double g[AR_MATERIAL_PARAMS]);
bool material_solve(int n, double A[AR_MATERIAL_PARAMS][AR_MATERIAL_PARAMS], double b[AR_MATERIAL_PARAMS]);

#endif
