# Sourced by the scripts that test with Python (c3d-readers.sh, test-python.sh): `venv DIR CHECK PKG…`
# makes the virtual environment DIR once (nothing installed globally) with the pinned packages PKG…,
# again only when the Python statement CHECK fails in it.
venv() {
  local dir=$1 check=$2
  shift 2
  if [ -x "$dir/bin/python" ] && "$dir/bin/python" -c "$check" 2>/dev/null; then return 0; fi
  rm -rf "$dir"
  if ! python3 -m venv "$dir" 2>/dev/null; then
    # Debian's python3 keeps venv in its own package
    [ "$(id -u)" -eq 0 ] || { echo "python3 -m venv failed; install python3-venv" >&2; return 1; }
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null
    rm -rf "$dir"; python3 -m venv "$dir"
  fi
  "$dir/bin/pip" install -q "$@"
}
