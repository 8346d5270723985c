#!/usr/bin/env bash
# Run the README's two commands, `make test` then `make demo`, on a bare Debian 12 machine: a
# minimal root built with debootstrap (variant minbase, plus git, make and ca-certificates), with
# nothing else installed, entered with chroot and a clean environment.
#
#   tools/fresh_root.sh [--keep] [TARGET...]     default targets: test demo
#
# What comes from the host: its apt sources, apt network settings and keys, CA certificates, pip
# configuration and resolver (the registries are reached the way the host reaches them), and
# /dev, /dev/pts (the tests' pseudo-terminals), /proc and /sys. /etc/hosts is written (minbase has
# none; ROS resolves `localhost` and the host name). And one interpreter: Debian 12 has no Python
# 3.8, which `make test` needs to run the ROS-free unit tests as on the robot's Noetic (issue 11),
# so the host's pyenv Python 3.8 (/root/.pyenv/versions/3.8*, the newest), when it has one, is
# bind-mounted read-only at the same path, where the Makefile looks for it (its own venv is made
# inside the root); without it that step says it is skipped. Everything else the package needs,
# its own Makefile must install. The commit under test is HEAD of this checkout, cloned into the
# root: uncommitted changes are not tested.
#
# The debootstrap tarball is cached outside the checkout, in $FRESH_ROOT_CACHE
# (default /var/cache/assembly_line_nav), keyed by suite, mirror and package list. The root itself
# lives in $FRESH_ROOT_TMP (default /var/tmp) and is removed afterwards unless --keep.
# Logs: $FRESH_ROOT_LOGS (default: a new directory under /var/tmp), one per target.
#
# Exit status: 0 when every target passed in the root; 1 when one failed; 2 when the root could
# not be built (not root, no debootstrap, no mirror, no mount permission), with one line saying
# what is missing. There is no fall-back to the host.
set -euo pipefail

SUITE=bookworm
INCLUDE=git,make,ca-certificates
CACHE=${FRESH_ROOT_CACHE:-/var/cache/assembly_line_nav}
TMPBASE=${FRESH_ROOT_TMP:-/var/tmp}
KEEP=0
TARGETS=()
for arg in "$@"; do
  case "$arg" in
    --keep) KEEP=1 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    -*) echo "fresh_root: unknown option $arg (allowed: --keep)" >&2; exit 2 ;;
    *) TARGETS+=("$arg") ;;
  esac
done
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(test demo)

REPO=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
COMMIT=$(git -C "$REPO" rev-parse HEAD)
LOGS=${FRESH_ROOT_LOGS:-$(mktemp -d "$TMPBASE/fresh_root-logs.XXXXXX")}
mkdir -p "$LOGS"

cannot() { echo "fresh_root: cannot build the Debian 12 root: $*" >&2; exit 2; }
say() { printf '[fresh root] %-9s %s\n' "$1" "$2"; }
now() { date +%s; }
since() { echo "$(( $(now) - $1 )) s"; }

# --- prerequisites -----------------------------------------------------------------------------
[ "$(id -u)" = 0 ] || cannot "it needs root (debootstrap, mount, chroot); run it as root"
if ! command -v debootstrap >/dev/null; then
  say install "debootstrap (the one host package this needs)"
  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap; } \
    > "$LOGS/host-debootstrap.log" 2>&1 \
    || cannot "no debootstrap and 'apt-get install debootstrap' failed (log: $LOGS/host-debootstrap.log)"
fi
if [ -n "$(git -C "$REPO" status --porcelain --untracked-files=no)" ]; then
  echo "fresh_root: note: uncommitted changes are not tested; the root gets commit $COMMIT" >&2
fi

# The Debian mirror the host's apt uses for the main suite (deb822 .sources or one-line .list).
mirror=$(
  { cat /etc/apt/sources.list.d/*.sources 2>/dev/null \
      | awk -v s="$SUITE" 'BEGIN{RS=""} $0 ~ ("Suites:[^\n]*[ ]" s "([ \n]|$)") || $0 ~ ("Suites: " s "([ \n]|$)") {
          if (match($0, /URIs:[ ]*[^ \n]+/)) { u = substr($0, RSTART, RLENGTH); sub(/URIs:[ ]*/, "", u); print u } }'
    cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null \
      | awk -v s="$SUITE" '$1 == "deb" { i = 2; if ($2 ~ /^\[/) { while ($i !~ /\]$/) i++; i++ } if ($(i+1) == s) print $i }'
  } | head -n 1 || true)
[ -n "$mirror" ] || cannot "no apt source for Debian '$SUITE' in /etc/apt/sources.list{,.d} to take the mirror from"

# --- the cached base tarball -------------------------------------------------------------------
mkdir -p "$CACHE" || cannot "the cache directory $CACHE cannot be made"
key=$(printf '%s %s %s' "$SUITE" "$mirror" "$INCLUDE" | md5sum | cut -c1-10)
tarball="$CACHE/debootstrap-$SUITE-minbase-$key.tgz"
if [ ! -s "$tarball" ]; then
  t0=$(now)
  work=$(mktemp -d "$TMPBASE/fresh_root-dbs.XXXXXX")
  debootstrap --variant=minbase --include="$INCLUDE" --make-tarball="$tarball.part" \
      "$SUITE" "$work" "$mirror" > "$LOGS/debootstrap-download.log" 2>&1 \
    || { rm -rf "$work" "$tarball.part"
         cannot "debootstrap could not download $SUITE from the host's mirror (log: $LOGS/debootstrap-download.log)"; }
  rm -rf "$work"
  mv "$tarball.part" "$tarball"
  say tarball "downloaded to $tarball ($(since "$t0"))"
else
  say tarball "cached: $tarball"
fi

# --- the root ----------------------------------------------------------------------------------
ROOTFS=$(mktemp -d "$TMPBASE/fresh_root.XXXXXX")
mounted=()
cleanup() {
  local i
  for (( i=${#mounted[@]}-1; i>=0; i-- )); do umount -l "${mounted[$i]}" 2>/dev/null || true; done
  if grep -q " $ROOTFS/" /proc/self/mountinfo; then
    echo "fresh_root: something is still mounted under $ROOTFS; not removing it" >&2
  elif [ "$KEEP" = 1 ]; then
    echo "fresh_root: root kept at $ROOTFS" >&2
  else
    rm -rf --one-file-system "$ROOTFS"
  fi
}
trap cleanup EXIT
mnt() {  # mnt TARGET MOUNT-ARGS...
  local target="$ROOTFS$1"; shift
  mkdir -p "$target"
  mount "$@" "$target" 2> "$LOGS/mount.log" || cannot "mount $* $target failed: $(head -c 200 "$LOGS/mount.log")"
  mounted+=("$target")
}

t0=$(now)
debootstrap --variant=minbase --include="$INCLUDE" --unpack-tarball="$tarball" \
    "$SUITE" "$ROOTFS" "$mirror" > "$LOGS/debootstrap.log" 2>&1 \
  || cannot "debootstrap could not unpack $tarball into $ROOTFS (log: $LOGS/debootstrap.log)"

# apt: the host's sources, keys and network settings (not its hooks, which call host programs).
rm -f "$ROOTFS/etc/apt/sources.list"
for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
  [ -f "$f" ] && cp "$f" "$ROOTFS$f"
done
for d in /etc/apt/trusted.gpg.d /etc/apt/keyrings; do [ -d "$d" ] && cp -a "$d/." "$ROOTFS$d/"; done
for f in /etc/apt/apt.conf.d/*; do
  [ -f "$f" ] && [ ! -e "$ROOTFS$f" ] && ! grep -q 'Invoke' "$f" && cp "$f" "$ROOTFS$f"
done
# CA certificates (the bundle and any local ones), resolver, pip configuration.
cp -a /usr/local/share/ca-certificates/. "$ROOTFS/usr/local/share/ca-certificates/" 2>/dev/null || true
cp -a /etc/ssl/certs/. "$ROOTFS/etc/ssl/certs/"
cp -L /etc/resolv.conf "$ROOTFS/etc/resolv.conf"
[ -e /etc/pip.conf ] && cp /etc/pip.conf "$ROOTFS/etc/pip.conf"
[ -d /etc/xdg/pip ] && mkdir -p "$ROOTFS/etc/xdg" && cp -a /etc/xdg/pip "$ROOTFS/etc/xdg/"
for f in .config/pip/pip.conf .pip/pip.conf; do
  [ -f "$HOME/$f" ] && mkdir -p "$(dirname "$ROOTFS/root/$f")" && cp "$HOME/$f" "$ROOTFS/root/$f"
done
host=$(hostname)
printf '127.0.0.1\tlocalhost\n127.0.1.1\t%s\n::1\tlocalhost ip6-localhost ip6-loopback\n' "$host" \
  > "$ROOTFS/etc/hosts"
echo "$host" > "$ROOTFS/etc/hostname"

mnt /proc -t proc proc
mnt /sys -t sysfs sysfs
mnt /dev --bind /dev
mnt /dev/pts --bind /dev/pts
mnt /dev/shm -t tmpfs -o mode=1777 tmpfs
# The host's Python 3.8 (see the header), read-only at the same path.
py38=$(ls -d /root/.pyenv/versions/3.8* 2>/dev/null | sort -V | tail -n 1 || true)
if [ -n "$py38" ] && [ -x "$py38/bin/python3.8" ]; then
  mnt "$py38" --bind -o ro "$py38"
  say py38 "$py38 mounted read-only (the host's Python 3.8, for make test's py38 step)"
else
  say py38 "no Python 3.8 under /root/.pyenv/versions on the host: make test skips its py38 step"
fi

git clone -q --no-hardlinks "$REPO" "$ROOTFS/root/assembly_line_nav"
git -C "$ROOTFS/root/assembly_line_nav" checkout -q --detach "$COMMIT"
say root "$ROOTFS: Debian $SUITE minbase, commit ${COMMIT:0:10} ($(since "$t0"))"

# --- the README's commands, in the root with a clean environment -------------------------------
status=0
for target in "${TARGETS[@]}"; do
  t0=$(now)
  say run "make $target (log: $LOGS/make-$target.log)"
  set +e
  chroot "$ROOTFS" /usr/bin/env -i HOME=/root LANG=C.UTF-8 TERM=dumb \
      PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
      /bin/bash -c "cd /root/assembly_line_nav && make $target" 2>&1 \
    | tee "$LOGS/make-$target.log" | sed -u 's/^/  | /'
  rc=${PIPESTATUS[0]}
  set -e
  if [ "$rc" = 0 ]; then say passed "make $target ($(since "$t0"))"
  else say FAILED "make $target: exit $rc ($(since "$t0"))"; status=1; fi
done
summary=$(grep -E '^([A-Za-z]+: )?[0-9]+ passed, [0-9]+ failed' "$LOGS/make-test.log" 2>/dev/null | tail -n 1 || true)
[ -z "$summary" ] || echo "$summary"
exit "$status"
