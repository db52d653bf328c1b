# Shared by the CLI tests (sourced): `fail`, `expect_exit`, `expect_error`, `json_field`. The sourcing script sets
# `checks=0` and counts its own checks with it.

fail() {
  echo "FAIL: $*"
  exit 1
}

# expect_exit NAME CODE EXPECTED_TEXT OUTPUT_FILE -- COMMAND...: that exit code, the text in the
# output, and no output file (nor temporary file) left behind.
expect_exit() {
  local name=$1 code=$2 want=$3 output=$4
  shift 5
  local out rc
  out=$("$@" 2>&1)
  rc=$?
  [ "$rc" -eq "$code" ] || fail "$name: exit code $rc, expected $code ($out)"
  grep -qF -- "$want" <<<"$out" || fail "$name: output lacks '$want': $out"
  [ ! -e "$output" ] || fail "$name: output file $output was written"
  ls "$(dirname "$output")" 2>/dev/null | grep -q '\.tmp' && fail "$name: temporary file left"
  echo "ok: $name: $(tail -n 1 <<<"$out")"
  checks=$((checks + 1))
}

# expect_error NAME EXPECTED_TEXT OUTPUT_FILE -- COMMAND...: exit code 1, one `lscan: error:` line
# holding the text, and no output file (nor temporary file) left behind.
expect_error() {
  local name=$1 want=$2 output=$3
  shift 4
  local out rc
  out=$("$@" 2>&1)
  rc=$?
  [ "$rc" -eq 1 ] || fail "$name: exit code $rc, expected 1 ($out)"
  grep -qF -- "$want" <<<"$out" || fail "$name: message lacks '$want': $out"
  grep -q '^lscan: error: ' <<<"$out" || fail "$name: not an 'lscan: error:' line: $out"
  [ ! -e "$output" ] || fail "$name: output file $output was written"
  ls "$(dirname "$output")" 2>/dev/null | grep -q '\.tmp' && fail "$name: temporary file left"
  echo "ok: $name: $(tail -n 1 <<<"$out")"
  checks=$((checks + 1))
}

# json_field FILE KEY: a value from lscan's one-line JSON summary.
json_field() {
  python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])' "$1" "$2"
}
