/* A window that shows RGB frames (GLFW, OpenGL through libepoxy), and the drawings laid over them. */
#ifndef AR_WINDOW_H
#define AR_WINDOW_H

#include "arcore.h"

#include <stdbool.h>

typedef struct ar_window ar_window;

/* A window of width x height pixels (the frames' size). AR_ENODEV when there is no display to open it
 * on (DISPLAY and WAYLAND_DISPLAY unset: the caller says so), or the display refuses one (logged). */
int ar_window_open(ar_window **out, const char *title, int width, int height);
/* Shows an RGB8 frame of the window's size and handles the window's events. False once the user has
 * closed the window or pressed Esc or Q. */
bool ar_window_show(ar_window *w, const ar_image *rgb8, const char *title);
/* What the window shows now, read back from its framebuffer (RGB8, the window's size; img
 * allocated when its data is NULL). */
int ar_window_read(ar_window *w, ar_image *rgb8);
void ar_window_close(ar_window *w);
/* Handles the window's events, waiting up to seconds for one. */
void ar_window_wait_events(ar_window *w, double seconds);
/* True once the user has closed the window. */
bool ar_window_closed(ar_window *w);
#define AR_KEY_ESCAPE 27
/* The keys typed since the last call, oldest first (characters as typed, 'h' for F1, AR_KEY_ESCAPE),
 * up to max: how many. */
int ar_window_keys(ar_window *w, int *keys, int max);
/* The window's drawable size now (the user may have resized it; the frame keeps its aspect). */
void ar_window_size(ar_window *w, int *width, int *height);

/* A hidden OpenGL 4.3 core context for another thread (the pipeline's); made on the window's thread
 * (NULL, with a message, when the display has none). Attach on the other thread before use, detach
 * after; destroy on the window's thread once that thread is done. */
void *ar_window_worker_context(ar_window *w);
int ar_window_context_attach(void *context);
void ar_window_context_detach(void *context);
void ar_window_context_destroy(void *context);

/* >>drawings over a frame ------------------------------------------------------------------ */

/* A grey frame as RGB8 (out allocated when its data is NULL). */
int ar_overlay_from_gray(const ar_image *gray, ar_image *rgb8);
/* A cols x rows grid over the image: covered cells tinted green (a quarter of the way), the cell
 * lines drawn dark. */
void ar_overlay_coverage(ar_image *rgb8, const bool *covered, int cols, int rows);
/* n points (x y pairs, pixels) as red crosses 7 px wide. */
void ar_overlay_points(ar_image *rgb8, const double *points, int n);

#endif
