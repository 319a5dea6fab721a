# Sourced by scripts/demo and scripts/test: make .venv and install into it.
#
# ensure_venv EXTRA   installs the project (editable) with extra EXTRA
#                     ("" for none), reinstalling only when pyproject.toml
#                     changed or EXTRA was not yet installed with it.

ensure_venv() {
  local extra="$1"
  local python="${PYTHON:-}"
  if [ -z "$python" ]; then
    for candidate in python3.11 python3; do
      if command -v "$candidate" >/dev/null 2>&1 &&
        "$candidate" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'
      then
        python="$candidate"
        break
      fi
    done
  fi
  if [ -z "$python" ]; then
    echo "drawing-drake needs Python 3.11 (python3.11 or python3 on PATH," \
      "or set PYTHON=/path/to/python3.11)." >&2
    exit 2
  fi
  if [ ! -x .venv/bin/python ]; then
    echo "creating .venv with $("$python" --version)"
    "$python" -m venv .venv
  fi
  local spec="."
  [ -n "$extra" ] && spec=".[$extra]"
  # The stamp names this pyproject.toml and lists the extras installed.
  local stamp
  stamp=".venv/.installed-$(sha256sum pyproject.toml | cut -c1-16)"
  if [ ! -f "$stamp" ] || ! grep -qxF "extra:$extra" "$stamp"; then
    echo "installing drawing-drake ($spec) into .venv"
    .venv/bin/python -m pip install --quiet --upgrade pip
    .venv/bin/python -m pip install --quiet -e "$spec"
    if [ ! -f "$stamp" ]; then
      rm -f .venv/.installed-*
      echo "extra:" >"$stamp"
    fi
    echo "extra:$extra" >>"$stamp"
  fi
}
