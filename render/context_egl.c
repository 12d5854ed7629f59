/* A headless GL 4.3+ core context through EGL: Mesa's surfaceless platform (llvmpipe here), else the
 * EGL device platform (NVIDIA's driver). */
#include "arrender.h"

#include <epoxy/egl.h>
#include <epoxy/gl.h>
#include <stdio.h>
#include <stdlib.h>

struct ar_gl_headless {
  EGLDisplay display;
  EGLContext context;
};

static EGLDisplay surfaceless_display(void) {
  if (!epoxy_has_egl_extension(EGL_NO_DISPLAY, "EGL_MESA_platform_surfaceless")) return EGL_NO_DISPLAY;
  return eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, NULL);
}

static EGLDisplay device_display(void) {
  if (!epoxy_has_egl_extension(EGL_NO_DISPLAY, "EGL_EXT_platform_device")) return EGL_NO_DISPLAY;
  EGLDeviceEXT devices[8];
  EGLint n = 0;
  if (!eglQueryDevicesEXT(8, devices, &n) || n < 1) return EGL_NO_DISPLAY;
  return eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, devices[0], NULL);
}

/* A debug context (the driver's full KHR_debug messages) in debug builds and with ARLUX_GL_DEBUG=1. */
static bool debug_context(void) {
#ifdef NDEBUG
  const char *asked = getenv("ARLUX_GL_DEBUG");
  return asked && asked[0] == '1';
#else
  return true;
#endif
}

/* A 4.3 core context on display d, current; EGL_NO_CONTEXT when the driver offers none. */
static EGLContext core_context(EGLDisplay d) {
  EGLint major, minor;
  if (!eglInitialize(d, &major, &minor) || !eglBindAPI(EGL_OPENGL_API)) return EGL_NO_CONTEXT;
  EGLint attrs[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 3,
                    EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                    EGL_CONTEXT_OPENGL_DEBUG, debug_context() ? EGL_TRUE : EGL_FALSE, EGL_NONE};
  EGLContext c = eglCreateContext(d, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attrs);
  if (c == EGL_NO_CONTEXT) return c;
  if (!eglMakeCurrent(d, EGL_NO_SURFACE, EGL_NO_SURFACE, c)) {
    eglDestroyContext(d, c);
    return EGL_NO_CONTEXT;
  }
  return c;
}

int ar_gl_headless_create(ar_gl_headless **out) {
  *out = NULL;
  ar_gl_headless *g = calloc(1, sizeof *g);
  if (!g) return AR_ENOMEM;
  EGLDisplay (*platforms[2])(void) = {surfaceless_display, device_display};
  for (int i = 0; i < 2 && g->context == EGL_NO_CONTEXT; i++) {
    g->display = platforms[i]();
    if (g->display == EGL_NO_DISPLAY) continue;
    g->context = core_context(g->display);
    if (g->context == EGL_NO_CONTEXT) eglTerminate(g->display);
  }
  if (g->context == EGL_NO_CONTEXT) {
    const char *vendor = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    ar_log(AR_LOG_ERROR, "headless GL: no EGL display gives an OpenGL 4.3 core context (EGL client extensions: %s); "
           "install Mesa's EGL driver (libegl-mesa0) or a GPU driver with EGL", vendor ? vendor : "none");
    free(g);
    return AR_ENODEV;
  }
  if (epoxy_gl_version() < 43) {
    ar_log(AR_LOG_ERROR, "headless GL: %s is older than OpenGL 4.3", ar_gl_describe());
    ar_gl_headless_destroy(g);
    return AR_ENODEV;
  }
  *out = g;
  return AR_OK;
}

void ar_gl_headless_destroy(ar_gl_headless *g) {
  if (!g) return;
  eglMakeCurrent(g->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(g->display, g->context);
  eglReleaseThread();
  /* The display stays initialised: it is the process's one EGL display, and eglTerminate makes Mesa
   * unload the driver, after which LeakSanitizer can no longer name the driver's own allocations
   * (kept for the process's life) to suppress them (tests/lsan.supp). */
  free(g);
}

const char *ar_gl_describe(void) {
  static char text[512];
  snprintf(text, sizeof text, "%s / %s / %s", (const char *)glGetString(GL_VENDOR),
           (const char *)glGetString(GL_RENDERER), (const char *)glGetString(GL_VERSION));
  return text;
}
