#!/usr/bin/env bash
# Checks the repository's C and C++ files against its one .clang-format and names every file
# that differs; exits 1 if any does. ctest runs it as the test `format` (label `format`), so
# scripts/test.sh fails on a violation.
#
#   scripts/check_format.sh [FILE...]    default: every tracked or new (not ignored) *.c,
#                                         *.h, *.cpp file of the repository
#
# Exits 77 (ctest: skipped, with this message) when clang-format is missing. Debian 12's
# clang-format is version 14; another version may lay out some lines differently, so the
# version is printed with the result. To fix a file: clang-format -i FILE.
set -euo pipefail
cd "$(dirname "$0")/.."
tool=""
for candidate in clang-format-14 clang-format; do
    if command -v "$candidate" >/dev/null; then
        tool=$candidate
        break
    fi
done
if [[ -z "$tool" ]]; then
    echo "format: clang-format not found (Debian: apt-get install clang-format); not checked"
    exit 77
fi
if (($#)); then
    files=("$@")
elif git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
    mapfile -t files < <(git ls-files --cached --others --exclude-standard -- '*.c' '*.h' '*.cpp')
else
    mapfile -t files < <(find . -path ./build\* -prune -o -type f \( -name '*.c' -o -name '*.h' \
        -o -name '*.cpp' \) -print | sed 's|^\./||' | sort)
fi
# One clang-format run over all files; each difference is reported as FILE:LINE:COL: error.
present=()
for f in "${files[@]}"; do
    [[ -f "$f" ]] && present+=("$f") # git lists files deleted in the work tree too
done
checked=${#present[@]}
bad=()
status=0
report=""
if ((checked)); then
    report=$("$tool" --dry-run --Werror "${present[@]}" 2>&1 >/dev/null) || status=$?
    mapfile -t bad < <(sed -n 's/^\(.*\):[0-9][0-9]*:[0-9][0-9]*: error: .*/\1/p' <<<"$report" |
        sort -u)
fi
version=$("$tool" --version | sed -n 's/.*version \([0-9.]*\).*/\1/p')
if ((checked == 0)); then
    echo "format: no C or C++ file found to check"
    exit 1
fi
if ((status != 0 && ${#bad[@]} == 0)); then
    # clang-format failed without naming a file that differs (a bad option, an unreadable file)
    echo "$report"
    echo "format: $tool failed (exit $status)"
    exit 1
fi
if ((${#bad[@]})); then
    printf 'format: not clang-formatted: %s\n' "${bad[@]}"
    echo "format: ${#bad[@]} of $checked files differ from .clang-format ($tool $version);" \
        "fix with: $tool -i FILE"
    exit 1
fi
echo "format: $checked files match .clang-format ($tool $version)"
