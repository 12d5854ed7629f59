/* Scene camera trajectories around the board: orbit, close and far, grazing, static, top-down,
 * calibration views, a sweep of the room lamp's highlight over the table, hand-held jerks; with a
 * smooth hand-held jitter (sums of sines with seeded phases). */
#include "synth_internal.h"

#include <math.h>

static void board_centre(const world *w, double c[3]) {
  double b[4];
  ar_board_bounds(&w->board, b);
  c[0] = (b[0] + b[2]) / 2, c[1] = (b[1] + b[3]) / 2, c[2] = 0;
}

/* Eye on a sphere around the target: distance d, elevation and azimuth in degrees. */
static void eye_at(const double target[3], double d, double el_deg, double az_deg, double eye[3]) {
  double el = el_deg * M_PI / 180, az = az_deg * M_PI / 180;
  eye[0] = target[0] + d * cos(el) * cos(az);
  eye[1] = target[1] + d * cos(el) * sin(az);
  eye[2] = target[2] + d * sin(el);
}

/* 0 before t0, 1 after t0 + length, smooth between (zero speed at both ends). */
static double smoothstep(double t0, double length, double t) {
  double x = fmin(1, fmax(0, (t - t0) / length));
  return x * x * (3 - 2 * x);
}

/* Hand-held with jerks, in cycles of 3 s: still for 1 s; a 25 degree turn about the board in 0.2 s
 * (up to 190 degrees/s) at 1.0 s and back in 0.15 s at 1.7 s; a 6 cm shift with a 10 degree tilt in
 * 0.2 s at 2.2 s and back in 0.12 s at 2.6 s; the hand's wobble while moving. Returns the wobble's
 * amplitude. */
static double handheld(const world *w, double t, double target[3], double eye[3]) {
  double c = fmod(t, 3.0);
  double turn = 25 * (smoothstep(1.0, 0.2, c) - smoothstep(1.7, 0.15, c));
  double shift = smoothstep(2.2, 0.2, c) - smoothstep(2.6, 0.12, c);
  eye_at(target, w->view_distance > 0 ? w->view_distance : 0.5, 60 + 10 * shift, -90 + turn, eye);
  target[0] += 0.06 * shift;
  return c < 1.0 ? 0 : 0.002;
}

int trajectory_pose(trajectory kind, const world *w, double frame, int frames, const double jitter[12],
                    ar_pose *T) {
  double target[3], eye[3], s = frames > 1 ? frame / (frames - 1) : 0;
  board_centre(w, target);
  double amp = 0.004; /* metres of hand-held wobble */
  switch (kind) {
  case TRAJ_ORBIT: eye_at(target, 0.65, 55 + 8 * sin(2 * M_PI * s), -120 + 90 * s, eye); break;
  case TRAJ_CLOSE_FAR: eye_at(target, 0.35 + 1.1 * s, 60, -100, eye); break;
  case TRAJ_GRAZING: eye_at(target, 0.55, 16 + 10 * s, -90 + 30 * s, eye); break;
  case TRAJ_STATIC: eye_at(target, w->view_distance > 0 ? w->view_distance : 0.6, 70, -90, eye), amp = 0; break;
  case TRAJ_TOPDOWN: /* fronto-parallel: straight above the board, hand-held */
    eye[0] = target[0], eye[1] = target[1], eye[2] = w->view_distance > 0 ? w->view_distance : 0.45, amp = 0.002;
    break;
  case TRAJ_CALIBRATION: /* views for intrinsics: all around, tilted 10..45 degrees, the board
                          * pushed towards every part of the image by aiming beside it */
  { /* a fisheye (about 150 degrees across) needs the board nearer and further off its axis */
    bool wide = w->scene_cam.model == AR_CAMERA_FISHEYE;
    double d = wide ? 0.22 : 0.42, reach = wide ? 2.5 : 1;
    eye_at(target, d + 0.08 * d / 0.42 * cos(2 * M_PI * 5 * s), 62 + 18 * sin(2 * M_PI * 3 * s), 720 * s, eye);
    target[0] += reach * 0.11 * cos(2 * M_PI * 7 * s), target[1] += reach * 0.08 * sin(2 * M_PI * 4 * s);
  }
    break;
  case TRAJ_HIGHLIGHT: /* the camera near the mirror direction of the room's lamp (elevation 68, azimuth
                        * 200 degrees) about a table point left of the board that moves along it: the
                        * lamp's highlight sweeps over the bare table, its core and its tails seen */
  {
    static const double mirror[3] = {0.3513, 0.1279, 0.9272};
    double p[3] = {-0.10 + 0.03 * sin(2 * M_PI * s), -0.10 + 0.40 * s, 0};
    for (int i = 0; i < 3; i++) eye[i] = p[i] + 0.55 * mirror[i];
    eye[0] += 0.06 * sin(2 * M_PI * 2 * s), eye[1] += 0.06 * cos(2 * M_PI * 1.5 * s);
    for (int i = 0; i < 2; i++) target[i] = (target[i] + p[i]) / 2;
  }
    break;
  case TRAJ_HANDHELD: amp = handheld(w, frame / 30.0, target, eye); break;
  default: return AR_EINVAL;
  }
  double t = frame / 30.0;
  for (int i = 0; i < 3; i++) {
    eye[i] += amp * (sin(2 * M_PI * 1.3 * t + jitter[i]) + 0.5 * sin(2 * M_PI * 3.1 * t + jitter[3 + i]));
    target[i] += amp * (sin(2 * M_PI * 0.9 * t + jitter[6 + i]) + 0.5 * sin(2 * M_PI * 2.3 * t + jitter[9 + i]));
  }
  static const double up[3] = {0, 0, 1}, north[3] = {0, 1, 0};
  return ar_pose_look_at(T, eye, target, kind == TRAJ_TOPDOWN ? north : up);
}
