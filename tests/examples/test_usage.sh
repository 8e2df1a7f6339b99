#!/usr/bin/env bash
# How a program of examples/, experiments/ or tools/ takes its arguments
# (examples/example_util.h): --help prints a usage text on stdout and exits 0; an unknown
# option exits 2; a malformed number for NUMBER_OPTION exits 2 with a message that names
# the option. ARGS are the rest of that call.
#
# usage: test_usage.sh PROGRAM [NUMBER_OPTION [ARGS...]]
set -euo pipefail
program=$1
shift
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
name=$(basename "$program")
out=$(mktemp)
err=$(mktemp)
trap 'rm -f "$out" "$err"' EXIT

status=0
"$program" --help >"$out" 2>"$err" || status=$?
[ "$status" -eq 0 ] || fail "$name --help exited with $status: $(cat "$err")"
grep -q '^usage: ' "$out" || fail "$name --help printed no 'usage: ' line: $(head -3 "$out")"
[ ! -s "$err" ] || fail "$name --help wrote to stderr: $(cat "$err")"

# Scripts take no options but --help.
case $name in
    *.sh) echo "usage_$name: ok"; exit 0 ;;
esac

status=0
"$program" --no-such-option >"$out" 2>"$err" || status=$?
[ "$status" -eq 2 ] || fail "$name --no-such-option exited with $status, not 2"

if (($#)); then
    option=$1
    shift
    for bad in 12x 1.5k -3 ""; do
        status=0
        "$program" "$option" "$bad" "$@" >"$out" 2>"$err" || status=$?
        [ "$status" -eq 2 ] || fail "$name $option '$bad' exited with $status, not 2"
        grep -q -- "$option" "$err" || fail "$name $option '$bad': the message does not name $option: $(cat "$err")"
    done
fi
echo "usage_$name: ok"
