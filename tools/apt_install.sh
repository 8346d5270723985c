# Install the Debian 12 packages this package needs and the machine lacks:
#
#   bash tools/apt_install.sh [ARGS of tools/apt_packages.py, e.g. --group view]
#
# The list comes from package.xml through tools/apt_packages.py, which needs Debian's python3: on
# a minimal Debian (no python3) that is installed first. apt's output goes to stderr; stdout gets
# one line, "N installed" or "all N present". Needs root, or sudo.
set -euo pipefail
cd "$(dirname "$0")/.."
sudo=""; [ "$(id -u)" = 0 ] || sudo=sudo
updated=0
apt_install() {
  [ "$updated" = 1 ] || { $sudo apt-get update -qq; updated=1; }
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "$@"
}
[ -x /usr/bin/python3 ] || apt_install python3 >&2
packages=$(/usr/bin/python3 tools/apt_packages.py "$@")
[ -n "$packages" ] || { echo "apt_install: tools/apt_packages.py printed no packages" >&2; exit 1; }
# shellcheck disable=SC2086
installed=$(dpkg-query -W -f='${db:Status-Status} ${Package}\n' $packages 2>/dev/null \
  | awk '$1 == "installed" {print $2}' || true)
missing=$(comm -23 <(printf '%s\n' $packages | sort -u) <(sort -u <<< "$installed") | tr '\n' ' ')
if [ -n "$missing" ]; then
  echo "apt: installing $missing" >&2
  # shellcheck disable=SC2086
  apt_install $missing >&2
  echo "$(echo $missing | wc -w) installed"
else
  echo "all $(echo $packages | wc -w) present"
fi
