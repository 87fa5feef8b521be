#!/usr/bin/env bash
# Every figure of the README's "What the comparison shows today", in one command: the
# study's controllers on the rigid floor (seeds 1–3, 12 s, lockstep), the ESS sweeps of its
# ch. 6, the recovery of its §7.4, the other terrains and the hardware settings (N = 10,
# averaged and ramp-fitted).
# Deterministic (lockstep): the same code gives the same tables. About 5 minutes here.
#
#   scripts/study.sh [OUT_DIR]      tables on stdout, every run's JSON in OUT_DIR (default out/study)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/study}"
mkdir -p "$out"
cargo build --release --bins
stance=./target/release/stance
cfg=config/sim.toml
common=(--duration 12 --seeds 1,2,3)

run() { # name, then compare arguments
    local name="$1"; shift
    echo
    echo "=== $name: stance compare $cfg $*"
    "$stance" compare "$cfg" "$@" --json "$out/$name.json" 2>/dev/null
}

run rigid --controllers pd,id-clf-qp,id-clf-qp-exact,id-clf-qp-estimated,id-clf-qp-sensed,id-clf-qp-ess "${common[@]}"
run ess-eps --controllers id-clf-qp-ess "${common[@]}" --sweep controller.qp.ess_eps_bar=none,10,3,1,0.3
run ess-offset --controllers id-clf-qp-ess "${common[@]}" --sweep controller.qp.ess_eps_bar=none,10 --sweep force.offset_scale=1,5,10
run ess-offset-small-eps --controllers id-clf-qp-ess "${common[@]}" --sweep controller.qp.ess_eps_bar=1,0.3,0.1 --sweep force.offset_scale=5,10
# The study's formulation where the defaults depart from it (README, "The study's formulation,
# tried as the default"): the QP from heel strike, F̂ without averaging, both.
study=(--controllers id-clf-qp-exact,id-clf-qp-estimated "${common[@]}")
run study-qp-from-heel-strike "${study[@]}" --set controller.qp_after_cycles=0
run study-window-1 "${study[@]}" --set force.window=1
run study-both "${study[@]}" --set controller.qp_after_cycles=0 --set force.window=1
# Stiffer output gains ν_pd than the defaults (100 s⁻², 20 s⁻¹), the rest as shipped.
gains=(--controllers id-clf-qp,id-clf-qp-exact,id-clf-qp-estimated "${common[@]}")
run gains-400-40 "${gains[@]}" --set "controller.qp.kp=[400.0,400.0]" --set "controller.qp.kd=[40.0,40.0]"
run gains-900-60 "${gains[@]}" --set "controller.qp.kp=[900.0,900.0]" --set "controller.qp.kd=[60.0,60.0]"
run recovery --controllers pd,id-clf-qp,id-clf-qp-exact,id-clf-qp-estimated,id-clf-qp-sensed "${common[@]}" --recovery 10
for t in rubber grass sand; do
    run "$t" --controllers pd,id-clf-qp,id-clf-qp-exact,id-clf-qp-estimated "${common[@]}" --set sim.terrain=$t
    run "$t-recovery" --controllers pd,id-clf-qp-estimated "${common[@]}" --recovery 10 --set sim.terrain=$t
    run "$t-ess" --controllers id-clf-qp-ess "${common[@]}" --sweep controller.qp.ess_eps_bar=none,10,3,1 --set sim.terrain=$t
done
run hardware --controllers pd,id-clf-qp,id-clf-qp-exact,id-clf-qp-estimated "${common[@]}" --set force.window=10
run hardware-recovery --controllers pd,id-clf-qp-estimated "${common[@]}" --recovery 10 --set force.window=10
# The same 10 cycles weighted to follow a ramp without lag instead of averaged (force.fit).
ramp=(--set force.window=10 --set force.fit=ramp)
run hardware-ramp --controllers pd,id-clf-qp,id-clf-qp-exact,id-clf-qp-estimated "${common[@]}" "${ramp[@]}"
run hardware-ramp-recovery --controllers pd,id-clf-qp-estimated "${common[@]}" --recovery 10 "${ramp[@]}"
echo
echo "study: every run's JSON in $out"
