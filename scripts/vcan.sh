#!/usr/bin/env bash
# vcan.sh — set up a virtual CAN interface on this machine's own kernel (a lab PC, a CI runner).
#
# Usage: scripts/vcan.sh [--check] [IFACE]      (IFACE defaults to vcan0)
#
#   Loads the vcan module, adds IFACE as a vcan interface and sets it up. Safe to run again: an
#   interface that is already there is left as it is (and set up if it was down). Needs root (or
#   sudo without a password) for anything it has to change; nothing when IFACE is already up.
#   --check changes nothing and only tells whether IFACE is an up CAN interface.
#
# Exit status: 0 when IFACE is an up CAN interface at the end; 1 when it cannot be set up, with
# the reason on stderr. Where the kernel has no CAN at all (the build machines of this project),
# use scripts/vcan-vm.sh, which runs the tests in a VM with a kernel that has it;
# scripts/vcan-tests.sh chooses between the two by itself.
set -euo pipefail

readonly PROG=vcan
log() { printf '%s: %s\n' "$PROG" "$*" >&2; }
fail() { log "cannot set up $iface: $*"; exit 1; }

check=0 iface=vcan0
while (($#)); do
  case $1 in
    --check) check=1; shift ;;
    -h|--help) sed -n '2,/^[^#]\|^$/{/^#/!d;s/^# \{0,1\}//;p}' "$0"; exit 0 ;;
    -*) log "unknown option $1"; exit 1 ;;
    *) iface=$1; shift ;;
  esac
done
[[ $iface =~ ^[A-Za-z0-9_.-]{1,15}$ ]] || { log "not an interface name: $iface"; exit 1; }

sys=/sys/class/net/$iface
# ARPHRD_CAN: the link type every CAN interface (vcan, slcan, real adapters) reports.
readonly ARPHRD_CAN=280
is_can() { [[ -r $sys/type && $(<"$sys/type") == "$ARPHRD_CAN" ]]; }
is_up() { (($(<"$sys/flags") & 0x1)); } # IFF_UP
report() { log "$iface is up (CAN, mtu $(<"$sys/mtu"), kernel $(uname -r))"; }

if [[ -e $sys ]]; then
  is_can || fail "it exists but is not a CAN interface (link type $(<"$sys/type"))"
  if is_up; then report; exit 0; fi
fi
((check == 0)) || fail "it is $([[ -e $sys ]] && echo down || echo missing)"

# Privilege for the changes: root, or sudo that does not ask.
as_root=()
if [[ $(id -u) != 0 ]]; then
  sudo -n true 2>/dev/null || fail "needs root: run it as root or with sudo"
  as_root=(sudo -n)
fi
command -v ip >/dev/null || fail "ip (iproute2) is missing: apt-get install iproute2"

if [[ ! -e $sys ]]; then
  # Built into the kernel, or a module: modprobe only for the latter, and its failure alone is
  # not fatal (a container may lack modprobe while the host kernel has vcan loaded).
  if [[ ! -d /sys/module/vcan ]]; then
    if command -v modprobe >/dev/null; then
      out=$("${as_root[@]}" modprobe vcan 2>&1) || log "modprobe vcan failed: ${out:-no message}"
    else
      log "no modprobe here (kmod); trying without it"
    fi
  fi
  if ! out=$("${as_root[@]}" ip link add dev "$iface" type vcan 2>&1); then
    # Another run may have added it in between.
    [[ -e $sys ]] || {
      if [[ ! -d /proc/net/can && ! -d /sys/module/can ]]; then
        fail "this kernel ($(uname -r)) has no CAN support (ip said: $out); use scripts/vcan-vm.sh"
      fi
      fail "ip link add dev $iface type vcan: $out (is the vcan module available for $(uname -r)?)"
    }
  fi
fi
out=$("${as_root[@]}" ip link set up dev "$iface" 2>&1) || fail "ip link set up dev $iface: $out"
if ! is_can || ! is_up; then fail "it is still not an up CAN interface"; fi
report
