/* The renderer's output images. */
#include "arrender.h"

void ar_render_output_free(ar_render_output *o) {
  if (!o) return;
  ar_image_free(&o->with);
  ar_image_free(&o->without);
  ar_image_free(&o->mask);
}
