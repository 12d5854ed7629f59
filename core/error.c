/* Error codes: one X-macro list in arcore.h gives the enum, the names and the messages. */
#include "arcore.h"

#include <errno.h>

const char *ar_strerror(int code) {
  switch (code) {
#define AR_ERROR_MSG(name, value, msg) \
  case (value):                        \
    return (msg);
    AR_ERROR_MAP(AR_ERROR_MSG)
#undef AR_ERROR_MSG
  default:
    return "unknown error";
  }
}

const char *ar_errname(int code) {
  switch (code) {
#define AR_ERROR_NAME(name, value, msg) \
  case (value):                         \
    return "AR_" #name;
    AR_ERROR_MAP(AR_ERROR_NAME)
#undef AR_ERROR_NAME
  default:
    return "AR_UNKNOWN";
  }
}

int ar_error_from_errno(int err) {
  switch (err) {
  case 0: return AR_OK;
  case ENOENT: case ENOTDIR: return AR_ENOENT;
  case ENOMEM: return AR_ENOMEM;
  case ENOSPC: case EFBIG: case EDQUOT: return AR_ENOSPC;
  case EEXIST: return AR_EEXIST;
  case EINVAL: return AR_EINVAL;
  case ERANGE: return AR_ERANGE;
  case ENODEV: case ENXIO: return AR_ENODEV;
  case ETIMEDOUT: return AR_ETIMEDOUT;
  case EBUSY: return AR_EBUSY;
  default: return AR_EIO;
  }
}
