#!/usr/bin/env bash
# The one Python environment of the tests that run other people's clients against pum-mock and
# read our files with other people's readers: a venv with, from PyPI and pinned,
#   PIPython, pyserial, pyusb   PI's own library and a raw pyserial lab script against the
#                               virtual C-867 (device-mock/tests/python_clients.rs)
#   canopen, python-can         a CANopen master against the CiA sensor nodes over slcan
#                               (tests/canopen_python.rs)
#   mcap                        Foxglove's MCAP reader on the run folders' run.mcap
#                               (tests/demo_quick.rs, scripts/check_run_mcap.py)
#   jsonschema                  the reference JSON Schema validator on report.json and soak.json
#                               against docs/schema/ (tests/report_schema.rs, tests/demo_quick.rs)
# Made once (a few seconds); quick when it is there. Prints the interpreter's path.
#
# Usage: scripts/python-env.sh [DIR]    DIR defaults to target/tmp/python-env, where the tests
#                                       look for it (their CARGO_TARGET_TMPDIR).
set -euo pipefail
cd "$(dirname "$0")/.."
dir="${1:-target/tmp/python-env}"
mkdir -p "$(dirname "$dir")"
requirements=(PIPython==2.11.0.6 pyserial==3.5 pyusb==1.3.1 canopen==2.4.1 python-can==4.6.1 mcap==1.6.0
  jsonschema==4.23.0)
modules='import pipython, serial, canopen, can, mcap, jsonschema'
# The requirements are part of the venv's name tag: a changed pin rebuilds it.
tag="$dir/ready-$(printf '%s\n' "${requirements[@]}" | sha256sum | cut -c1-16)"
# Tests run in parallel processes: one makes the venv, the others wait for it.
exec 9>"$dir.lock"
flock 9
py="$dir/bin/python"
if [ -x "$py" ] && [ -e "$tag" ] && "$py" -c "$modules" 2>/dev/null; then
  echo "$py"
  exit 0
fi
rm -rf "$dir"
python3 -m venv "$dir" >&2
"$py" -m pip install --quiet --disable-pip-version-check "${requirements[@]}" >&2
"$py" -c "$modules" >&2
touch "$tag"
echo "$py"
