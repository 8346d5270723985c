# Sourced by a Makefile recipe (the Makefile runs each recipe in one shell): `step NAME WHAT`
# sends the rest of the recipe's output to $STEP_LOGS/NAME.log and prints one line when the
# recipe ends, with its time, or, when it fails, the tail of that log.
#
#   step apt "Debian packages"      ->  [setup] apt      Debian packages: 35 installed   41.2 s
#
# The recipe may set STEP_NOTE to say what it did (appended after WHAT).

STEP_TAIL_LINES=${STEP_TAIL_LINES:-40}

_step_now_ms() { date +%s%3N; }

_step_done() {
  local rc=$? dt
  dt=$(( $(_step_now_ms) - _step_t0 ))
  exec 1>&3 2>&4
  local what=$_step_what
  [ -z "${STEP_NOTE:-}" ] || what="$what: $STEP_NOTE"
  if [ "$rc" = 0 ]; then
    printf '[%s] %-8s %-52s %6d.%01d s\n' "$_step_phase" "$_step_name" "$what" \
      $((dt / 1000)) $((dt % 1000 / 100))
  else
    printf '[%s] %-8s %s FAILED (exit %s after %d s); last lines of %s:\n' "$_step_phase" \
      "$_step_name" "$what" "$rc" $((dt / 1000)) "$_step_log"
    tail -n "$STEP_TAIL_LINES" "$_step_log" | sed 's/^/    /'
  fi
  exit "$rc"
}

# step NAME WHAT [PHASE]  (PHASE: the bracketed word, default "setup")
step() {
  _step_name=$1 _step_what=$2 _step_phase=${3:-setup}
  mkdir -p "$STEP_LOGS"
  _step_log=$STEP_LOGS/$_step_name.log
  _step_t0=$(_step_now_ms)
  exec 3>&1 4>&2 >"$_step_log" 2>&1
  trap _step_done EXIT
}
