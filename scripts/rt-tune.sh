#!/usr/bin/env bash
# Real-time tuning for the prosthesis computer (run as root; each step says what it does).
# Not needed for simulation or CI. Undo by rebooting.
set -euo pipefail

echo "RT throttling: let SCHED_FIFO tasks use 100 % of a CPU (default 95 %: a spinning"
echo "SCHED_FIFO process is otherwise stalled ~50 ms every second)."
echo -1 > /proc/sys/kernel/sched_rt_runtime_us

if ls /sys/devices/system/cpu/cpu*/cpufreq/scaling_governor >/dev/null 2>&1; then
  echo "CPU frequency governor: performance (no frequency ramps inside a cycle)."
  for g in /sys/devices/system/cpu/cpu*/cpufreq/scaling_governor; do echo performance > "$g"; done
fi

echo "Memory locking: raise the memlock limit for this shell (mlockall of shared memory)."
ulimit -l unlimited || echo "  could not raise memlock; set it in /etc/security/limits.conf"

cat <<'NOTE'
Further steps that need a reboot or the boot loader (see README, "Real-time set-up"):
  - isolate the control CPU(s): kernel arguments  isolcpus=1 nohz_full=1 rcu_nocbs=1
  - a PREEMPT_RT kernel where available
  - move IRQs off the isolated CPU: echo 1 > /proc/irq/<n>/smp_affinity (CPU 0 mask)
  - pin the processes with `cpu = 1` and `priority = 80..90` in the run configuration
/dev/cpu_dma_latency is held at 0 by each stance process itself while it runs.
NOTE
