/* Inside tracking: what the board's pose and the rectified re-detection share. */
#ifndef TRACKING_INTERNAL_H
#define TRACKING_INTERNAL_H

#include "artracking.h"

/* The rotation taking the unit vector m to +z (rows: the virtual camera's axes in the camera). */
void tracking_rotation_to_axis(const double m[3], double R[9]);

#endif
