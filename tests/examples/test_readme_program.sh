#!/usr/bin/env bash
# The README's host programs compile as written: every ```c block of README.md that has a
# main() is built against the public header and the shared library with -Werror (the
# fragments without a main are parts of a host, not programs). Training takes minutes, so
# the programs are built, not run.
#   test_readme_program.sh C_COMPILER REPO_DIR LIBRARY_DIR WORK_DIR
set -euo pipefail
cc=$1
repo=$2
libdir=$3
dir=$4
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
enter_fresh_dir "$dir"
awk -v out="$dir/readme" '
    /^```c$/ { inside = 1; text = ""; next }
    /^```$/ && inside {
        if (text ~ /int main\(/) { n++; printf "%s", text > (out "_" n ".c"); close(out "_" n ".c") }
        inside = 0; next
    }
    inside { text = text $0 "\n" }' "$repo/README.md"
shopt -s nullglob
programs=("$dir"/readme_*.c)
[[ ${#programs[@]} -ge 1 ]] || fail "README.md has no C program with a main()"
for p in "${programs[@]}"; do
    "$cc" -std=c99 -Wall -Wextra -Werror -I "$repo/include" "$p" -L "$libdir" -lcac -lm \
        -o "${p%.c}" || fail "$(basename "$p") (from README.md) does not compile"
done
echo "${#programs[@]} README program(s) compiled"
