#!/usr/bin/env bash
# vcan-tests.sh — build and run the vcan test group: the tests that need a kernel CAN interface.
#
# Usage: scripts/vcan-tests.sh [--host | --vm] [--timeout SECS] [-- TEST-ARGS...]
#
#   Builds the group on this machine, then runs it on vcan0: right here when this kernel has vcan
#   (scripts/vcan.sh sets it up), else inside a qemu VM with Debian's kernel (scripts/vcan-vm.sh;
#   the first run there downloads and caches ~90 MB, later runs only boot, ~10 s).
#   --host / --vm force one way; --timeout bounds the VM run (default 900 s); TEST-ARGS go to
#   every test binary (libtest's: a name filter, --nocapture, --test-threads N, ...).
#
# The group is every integration test target whose name starts with `vcan_` (a file
# `tests/vcan_*.rs`) in any workspace member, built with the `vcan_tests` feature of every
# member that declares one (today pum-bridge/vcan_tests). To add a test to the group, add
# `tests/vcan_<what>.rs` beginning with `#![cfg(feature = "vcan_tests")]` to a crate that has a
# `vcan_tests` feature (add the feature to its Cargo.toml if it has none); nothing to list here.
# Without the feature such a file compiles to an empty test binary, so plain `cargo test` skips it.
# Only the group is built (`cargo test --workspace --test 'vcan_*' --no-run`): a test elsewhere
# that does not compile at the moment does not hold the group up. The binaries run one after
# another (they share vcan0), each in its package's folder with CARGO_MANIFEST_DIR set, as cargo
# test would run them.
#
# Exit status: 0 when every binary passed; non-zero otherwise (the first failing binary's status,
# 124 for a VM timeout, 125 when the VM could not run, 1 for a build failure or an empty group).
set -euo pipefail

readonly PROG=vcan-tests
log() { printf '%s: %s\n' "$PROG" "$*" >&2; }
die() { log "error: $*"; exit 1; }

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd -P)
root=$(cd "$here/.." && pwd -P)
mode=auto timeout_s=900 test_args=()
while (($#)); do
  case $1 in
    --host) mode=host; shift ;;
    --vm) mode=vm; shift ;;
    --timeout) timeout_s=${2:?--timeout needs seconds}; shift 2 ;;
    -h|--help) sed -n '2,/^[^#]\|^$/{/^#/!d;s/^# \{0,1\}//;p}' "$0"; exit 0 ;;
    --) shift; test_args=("$@"); break ;;
    *) die "unknown argument $1 (test arguments go after --)" ;;
  esac
done
cd "$root"

if ! command -v jq >/dev/null; then
  [[ $(id -u) == 0 ]] || die "jq is missing (apt-get install jq)"
  log "installing jq"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends jq >&2 \
    || { apt-get update -qq >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends jq >&2; } \
    || die "apt-get install jq failed"
fi

# --- build ------------------------------------------------------------------------------------
features=$(cargo metadata --no-deps --format-version 1 \
  | jq -r '[.packages[] | select(.features | has("vcan_tests")) | .name + "/vcan_tests"] | join(",")')
[[ -n $features ]] || die "no workspace member declares a vcan_tests feature"
log "building the vcan tests (features $features)"
t_build=$SECONDS
# Diagnostics go to stderr as usual; the JSON on stdout names each test binary.
if ! cargo test --workspace --features "$features" --test 'vcan_*' --no-run \
  --message-format=json-render-diagnostics \
  >"${TMPDIR:-/tmp}/vcan-tests.$$.json"; then
  rm -f "${TMPDIR:-/tmp}/vcan-tests.$$.json"
  die "the build failed"
fi
mapfile -t group < <(jq -r 'select(.reason == "compiler-artifact" and .executable != null
    and (.target.kind | index("test")) and (.target.name | startswith("vcan_")))
  | [.target.name, .package_id, (.manifest_path | sub("/[^/]*$"; "")), .executable] | @tsv' \
  "${TMPDIR:-/tmp}/vcan-tests.$$.json" | sort -u)
rm -f "${TMPDIR:-/tmp}/vcan-tests.$$.json"
((${#group[@]})) || die "no test target named vcan_* was built (is there a tests/vcan_*.rs?)"
log "built in $((SECONDS - t_build)) s; the group: $(printf '%s\n' "${group[@]}" | cut -f1 | paste -sd' ')"

# --- where to run -----------------------------------------------------------------------------
if [[ $mode == auto ]]; then
  if out=$("$here/vcan.sh" 2>&1); then
    mode=host
    printf '%s\n' "$out" >&2
  else
    mode=vm
    log "no vcan0 on this kernel (${out##*$'\n'vcan: }); running the group in the VM"
  fi
elif [[ $mode == host ]]; then
  "$here/vcan.sh" || die "--host, but vcan0 cannot be set up here"
fi

name_of() { cut -f1 <<<"$1"; }
dir_of() { cut -f3 <<<"$1"; }
exe_of() { cut -f4 <<<"$1"; }
pkg_of() { # the package name out of a package id (path+file:///x/y#name@0.1.0 or ...#0.1.0)
  local id; id=$(cut -f2 <<<"$1"); id=${id##*#}
  if [[ $id == *@* ]]; then printf '%s\n' "${id%@*}"; else basename "$(dir_of "$1")"; fi
}

if [[ $mode == host ]]; then
  status=0 passed=0 failed=0
  for t in "${group[@]}"; do
    log "running $(name_of "$t")"
    if (cd "$(dir_of "$t")" && CARGO_MANIFEST_DIR=$(dir_of "$t") CARGO_PKG_NAME=$(pkg_of "$t") \
      "$(exe_of "$t")" "${test_args[@]}"); then
      passed=$((passed + 1))
    else
      rc=$?; failed=$((failed + 1)); ((status)) || status=$rc
    fi
  done
  log "vcan group on this kernel: $passed binaries passed, $failed failed"
  exit "$status"
fi

# One VM for the whole group: one boot, the binaries in turn.
vm_args=(--timeout "$timeout_s" --cwd "$root" --) first=1
for t in "${group[@]}"; do
  ((first)) || vm_args+=(---)
  first=0
  vm_args+=(env -C "$(dir_of "$t")" "CARGO_MANIFEST_DIR=$(dir_of "$t")" "CARGO_PKG_NAME=$(pkg_of "$t")"
    "$(exe_of "$t")" "${test_args[@]}")
done
t_vm=$SECONDS
rc=0
"$here/vcan-vm.sh" "${vm_args[@]}" || rc=$?
log "VM stage took $((SECONDS - t_vm)) s (boot included) for ${#group[@]} test binaries; exit status $rc"
exit "$rc"
