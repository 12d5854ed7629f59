/* Internal to capture: shared by the recording writer, reader and checker. */
#ifndef AR_RECORDING_INTERNAL_H
#define AR_RECORDING_INTERNAL_H
#include "arcapture.h"

#define AR_INDEX_HEADER                                                                  \
  "#timestamp [ns],filename,sequence,driver_timestamp [ns],exposure_requested [us],"     \
  "exposure [us],gain,bracket_id,bracket_index,flags,bytes,crc32"
#define AR_EVENTS_HEADER "#timestamp [ns],stream,event,detail"

/* Stream names are folder names: [A-Za-z0-9_-], 1..31 bytes. */
bool ar_stream_name_ok(const char *name);
/* "<dir>/<rel>" into out; AR_ERANGE when it does not fit. */
int ar_path_join(char *out, size_t size, const char *dir, const char *rel);
/* Why a `bracket` event's detail is not "id N: SEQ@US ..." (NULL: it is). */
const char *ar_bracket_event_problem(const char *detail);
#endif
