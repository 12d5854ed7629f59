# Sourced by the CLI tests that run GL processes. LeakSanitizer's tracer sometimes crashes at exit in
# these many-threaded processes (llvmpipe's threads; google/sanitizers#1353): "LeakSanitizer has
# encountered a fatal error" with no leak report, an infrastructure failure, not a finding.

# True when ERRFILE holds that crash and no leak report.
lsan_tracer_crashed() {
  grep -q "LeakSanitizer has encountered a fatal error" "$1" && ! grep -q "detected memory leaks" "$1"
}

# run_once_more_on_tracer_crash SECONDS OUT ERR CMD...: CMD under timeout, stdout to OUT, stderr to ERR;
# run once more when it failed by the tracer's crash (said on stderr of the test); its status.
run_once_more_on_tracer_crash() {
  local seconds=$1 out=$2 err=$3 rc try
  shift 3
  for try in 1 2; do
    timeout "$seconds" "$@" >"$out" 2>"$err"
    rc=$?
    [ $rc -ne 0 ] && [ $try -eq 1 ] && lsan_tracer_crashed "$err" || break
    echo "$(basename "$0"): LeakSanitizer's tracer crashed at exit (google/sanitizers#1353), not a leak: once more" >&2
  done
  return $rc
}
