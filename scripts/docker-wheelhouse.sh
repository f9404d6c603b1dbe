#!/usr/bin/env bash
# Make build/wheelhouse: every file of requirements/requirements.lock, downloaded on the
# host by pip with the lock's hashes checked, for the image build to install from with
# no index (pip inside a build may not reach or trust a registry). Also pip itself, at
# the version bootstrap.sh installs, with its hash here.
#
# The downloads are kept per lock on this machine (TWOKPI_WHEEL_CACHE, default
# ~/.cache/twokpi/wheelhouse/<hash of lock and this script>), so a fresh clone only
# links them in: `pip download` of the whole lock takes about 40 s even from pip's cache.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/docker-common.sh

case "${1:-}" in
  -h|--help)
    echo "usage: scripts/docker-wheelhouse.sh   (no options)"
    echo "Fill build/wheelhouse from requirements/requirements.lock (hash-checked pip download)."
    exit 0 ;;
  "") ;;
  *) die "unknown argument $1 (see --help)" ;;
esac

lock=requirements/requirements.lock
pip=.venv/bin/pip
[ -x "$pip" ] || die "no $pip: run scripts/bootstrap.sh first"
key=$(cat "$lock" "$0" | sha256sum | cut -c1-16)
cache=${TWOKPI_WHEEL_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/twokpi/wheelhouse}/$key
out=build/wheelhouse

# pip prints hundreds of "Location 'file:///...' is ignored" lines on these machines.
download() {
  "$pip" download --quiet --no-deps --require-hashes -d "$cache" "$@" 2>&1 \
    | { grep -v -e 'is ignored' -e '^Looking in' || true; }
  return "${PIPESTATUS[0]}"
}

if [ ! -f "$cache/.complete" ]; then
  say "downloading the lock's files into $cache (hashes checked)"
  rm -rf "$cache" && mkdir -p "$cache"
  # The files the lock names for this host's Python 3.11 and platform, the image's too.
  download -r "$lock" || die "pip download of $lock failed (above)"
  download -r <(echo "pip==24.3.1 --hash=sha256:3790624780082365f47549d032f3770eeb2b1e8bd1f7b2e02dace1afa361b4ed") \
    || die "pip download of pip 24.3.1 failed (above)"
  touch "$cache/.complete"
fi
if [ "$(cat "$out/.key" 2>/dev/null)" != "$key" ]; then
  rm -rf "$out" && mkdir -p "$out"
  # Hard links where the cache is on the same file system, else copies.
  cp -al "$cache"/. "$out"/ 2>/dev/null || cp -a "$cache"/. "$out"/
  echo "$key" > "$out/.key"
fi
say "$out: $(find "$out" -name '*.whl' -o -name '*.tar.gz' | wc -l) files, $(du -sh "$out" | cut -f1)"
