#!/usr/bin/env bash
# Bring up a CAN interface for stance's can-io (SocketCAN back end), with checks.
#
#   sudo scripts/can-up.sh can0 [BITRATE] [DATA_BITRATE]   a real controller
#   sudo scripts/can-up.sh vcan0                            a virtual one (modprobe vcan)
#   scripts/can-up.sh --check can0                          only report its state
#
# BITRATE defaults to 1000000 (1 Mbit/s: AK-series MIT mode and most CANopen drives).
# DATA_BITRATE switches on CAN FD with that data-phase bit rate (e.g. 5000000) — only if
# every node on the bus speaks FD (the AK drives do not; an FD insole on its own bus may).
# restart-ms 100 lets the controller recover from bus-off by itself; can-io sees the bus-off
# error frame and enters safe mode meanwhile.
#
# Then the real-time tuning of the prosthesis computer: sudo scripts/rt-tune.sh
# And the run: stance run config/hardware.toml
set -euo pipefail

die() { echo "can-up: $*" >&2; exit 1; }

check_only=0
if [[ "${1:-}" == "--check" ]]; then
    check_only=1
    shift
fi
iface="${1:-}"
bitrate="${2:-1000000}"
dbitrate="${3:-}"

[[ -n "$iface" ]] || die "usage: $0 [--check] <can0|vcan0|…> [bitrate] [data-bitrate]"
[[ "$iface" =~ ^[A-Za-z0-9_-]{1,15}$ ]] || die "interface name \"$iface\" is not allowed (1-15 of A-Z a-z 0-9 _ -)"
command -v ip >/dev/null || die "the 'ip' command (iproute2) is missing: apt-get install iproute2"

show_state() {
    echo "can-up: $iface:"
    ip -details link show "$iface" | sed 's/^/    /'
    if [[ "$(cat "/sys/class/net/$iface/operstate" 2>/dev/null)" == "down" ]]; then
        echo "can-up: $iface is DOWN" >&2
        return 1
    fi
    return 0
}

if (( check_only )); then
    ip link show "$iface" >/dev/null 2>&1 || die "no interface $iface (ip link show lists none)"
    show_state
    exit $?
fi

[[ $EUID -eq 0 ]] || die "needs root (ip link set / modprobe): run with sudo"

if [[ "$iface" == vcan* ]]; then
    if ! ip link show "$iface" >/dev/null 2>&1; then
        modprobe vcan 2>/dev/null || die "modprobe vcan failed: this kernel has no vcan module (containers and many VMs have no CAN at all; use the virtual bus: backend = \"virtual\")"
        ip link add dev "$iface" type vcan || die "cannot create $iface"
    fi
    ip link set up "$iface" || die "cannot set $iface up"
    show_state
    echo "can-up: $iface is up (virtual; no bit rate). Try: candump $iface"
    exit 0
fi

# A real controller: its driver must have created the interface.
if ! ip link show "$iface" >/dev/null 2>&1; then
    modprobe can 2>/dev/null || true
    modprobe can_raw 2>/dev/null || true
    die "no interface $iface: is the CAN adapter connected and its driver loaded? (USB adapters: gs_usb, peak_usb; on-board: check dmesg | grep -i can)"
fi
[[ "$bitrate" =~ ^[0-9]+$ ]] && (( bitrate >= 10000 && bitrate <= 1000000 )) \
    || die "bit rate $bitrate is not allowed: 10000..=1000000 bit/s (classic CAN)"
args=(type can bitrate "$bitrate" restart-ms 100)
if [[ -n "$dbitrate" ]]; then
    [[ "$dbitrate" =~ ^[0-9]+$ ]] && (( dbitrate >= bitrate && dbitrate <= 12000000 )) \
        || die "data bit rate $dbitrate is not allowed: between the bit rate ($bitrate) and 12000000"
    args+=(dbitrate "$dbitrate" fd on)
fi

# The bit rate can only change while the interface is down.
ip link set down "$iface"
ip link set "$iface" "${args[@]}" \
    || die "ip link set $iface ${args[*]} failed (does the controller support this rate${dbitrate:+ and CAN FD}?)"
# A deeper transmit queue than the default 10: two drives and a burst at start-up.
ip link set "$iface" txqueuelen 128 || true
ip link set up "$iface" || die "cannot set $iface up"
show_state
state="$(ip -details link show "$iface" | grep -o 'state [A-Z-]*' | tail -1 || true)"
echo "can-up: $iface up at $bitrate bit/s${dbitrate:+, FD data $dbitrate bit/s} (controller ${state:-state unknown})"
echo "can-up: ERROR-PASSIVE or BUS-OFF above means wiring, termination (120 Ω at both ends) or a bit-rate mismatch"
