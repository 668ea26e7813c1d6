# Sourced by the command-line tests (`. "$(dirname "$0")/common.sh"`), called as
# `TEST.sh TRACETWIN SOURCE_DIR`: strict mode, $exe and $src, a temporary folder $tmp removed
# on exit, and `fail MESSAGE` (to stderr, exit 1).
set -euo pipefail
exe=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
