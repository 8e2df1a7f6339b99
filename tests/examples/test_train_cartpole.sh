#!/usr/bin/env bash
# The main job at tiny budgets: stage-2 snapshots are validated, the delivered agent is the
# snapshot the rule picks (safest on validation, then closest to the target, the later one
# on ties), no snapshot file is left behind, the delivered agent goes through
# certification, calibration, export and the shield, and the half-precision comparison, and
# --select-every 0 keeps the last policy.
#
# usage: test_train_cartpole.sh TRAIN_CARTPOLE CERTIFY_CARTPOLE SHIELD_CARTPOLE
#                               QUERY_PRECISION WORK_DIR
set -euo pipefail

train=$1
certify=$2
shield=$3
precision=$4
work=$5

source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
enter_fresh_dir "$work"

"$train" --seed 5 --stage1 3000 --stage2 4000 --select-every 1000 --episodes 4 --mid-eval \
    --out agent.cac > run.out
cat run.out
grep -q '^after stage 1: ' run.out || fail "no stage-1 evaluation"
grep -q '^after 2000 stage-2 steps: ' run.out || fail "no mid-stage-2 evaluation"
grep -q '^after stage 2 (last policy): ' run.out || fail "no evaluation of the last policy"
grep -q '^after stage 2 (selected snapshot): ' run.out || fail "no evaluation of the selection"
[ "$(grep -c 'validation safe' run.out)" -eq 4 ] || fail "expected 4 validated snapshots"
[ -f agent.cac ] || fail "agent.cac not saved"
[ ! -e agent.cac.snapshot ] || fail "snapshot file left behind"

# The snapshot the rule picks from the validation lines must be the one the job selected.
want=$(sed -nE 's/.*stage-2 step +([0-9]+): validation safe +([0-9.]+)%, target +([0-9.]+)%.*/\1 \2 \3/p' run.out |
    awk 'BEGIN { bs = -1; bt = -1 }
         { if ($2 > bs || ($2 == bs && $3 >= bt)) { bs = $2; bt = $3; step = $1 } }
         END { print step }')
got=$(sed -nE 's/^selected the stage-2 snapshot at step ([0-9]+) .*/\1/p' run.out)
[ -n "$got" ] || fail "no selection line"
[ "$got" = "$want" ] || fail "selected step $got, the rule picks $want"
# ... and the agent in hand after the selection scores what that snapshot scored.
chosen=$(sed -nE 's/^selected the stage-2 snapshot at step [0-9]+ \(validation seed [0-9]+: (safe [0-9.]+%, target [0-9.]+%)\)$/\1/p' run.out)
again=$(sed -nE 's/^delivered agent on validation seed [0-9]+: (safe [0-9.]+%, target [0-9.]+%)$/\1/p' run.out)
[ -n "$chosen" ] && [ "$chosen" = "$again" ] || fail "delivered agent scores '$again', the snapshot '$chosen'"

# The safety runtime on the delivered agent: certified, calibrated, exported; the exported
# file answers like the full agent on every held-out state, and the shield runs on it.
"$certify" agent.cac --certificate certificate.cac --certify-steps 30000 \
    --calibration-states 400 --heldout 60 --grid-json grid.json --grid 3 --grid-rollouts 2 \
    > certify.out || fail "certify_cartpole failed"
cat certify.out
grep -qE '^calibrated on 400 states \([0-9]+ unsafe within 500 steps\): threshold [0-9.]+' certify.out ||
    fail "no calibration line"
[ "$(grep -c 'exported and full agent answered alike on 60 of 60 states' certify.out)" -eq 3 ] ||
    fail "the exported certificate answered unlike the full agent"
grep -q 'over the whole track, velocities up to +-2.5$' certify.out || fail "not covered to +-2.5"
grep -q '^held-out, velocities up to +-2.5 ' certify.out || fail "no held-out check at +-2.5"
grep -aq 'shield_gate=state' certificate.cac && grep -aq 'shield_margin=0.006' certificate.cac ||
    fail "the certificate does not carry the shield's setting"
[ -f certificate.cac ] || fail "certificate.cac not exported"
[ "$(stat -c %s certificate.cac)" -lt "$(stat -c %s agent.cac)" ] || fail "export not smaller"
status=0
"$shield" certificate.cac --episodes 5 > shield.out || status=$?
cat shield.out
[ "$status" -eq 0 ] || [ "$status" -eq 3 ] || fail "shield_cartpole exited with $status"
[ "$(grep -cE '^(wall|beyond|random|sweep) +[0-9.]+% +[0-9.]+% +[0-9.]+%' shield.out)" -eq 4 ] ||
    fail "shield_cartpole printed no row per controller"
# --grid-json: the Fig. 4 data, a 3 x 3 grid of every matrix, written atomically.
grep -qE '^grid: 3 x 3 cells of \(x, theta\) at rest, 2 rollouts each: wrote grid.json' certify.out ||
    fail "no grid line"
[ ! -e grid.json.tmp ] || fail "grid.json.tmp left behind"
for key in certificate certified safe_rate discounted_return; do
    [ "$(tr -d '\n ' < grid.json | grep -oE "\"$key\":\[(\[[^]]*\],?){3}\]" | wc -l)" -eq 1 ] ||
        fail "grid.json has no 3 x 3 $key"
done
if "$certify" agent.cac --grid 0 2> certify.err; then fail "--grid 0 accepted"; fi
grep -q -- '--grid' certify.err || fail "no message naming --grid"
if "$certify" agent.cac --calibration-states 12x 2> certify.err; then fail "12x accepted"; fi
grep -q 'calibration-states' certify.err || fail "no message naming --calibration-states"
before=$(md5sum < agent.cac)
if "$certify" agent.cac --shield-options 'shield_gate=maybe' 2> certify.err; then
    fail "shield_gate=maybe accepted"
fi
grep -q -- '--shield-options' certify.err || fail "no message naming --shield-options"
[ "$(md5sum < agent.cac)" = "$before" ] || fail "a rejected --shield-options changed agent.cac"
if "$certify" agent.cac --cover-velocity -1 2> certify.err; then fail "-1 accepted"; fi
grep -q 'cover-velocity' certify.err || fail "no message naming --cover-velocity"
"$shield" --help | grep -q 'usage' || fail "shield_cartpole --help printed no usage"

# Half-precision queries answer within 1e-3 of the float certificate on visited states.
"$precision" agent.cac cartpole --episodes 3 --seed 7 > precision.out || fail "query_precision failed"
cat precision.out
awk '/queries \(V and Q\)/ { for (i = 1; i < NF; ++i) if ($i == "|certificate|") c = $(i + 2);
                              ok = (c != "" && c + 0 < 1e-3) } END { exit !ok }' precision.out ||
    fail "half and float certificates differ by 1e-3 or more"
if "$precision" agent.cac cartpole --episodes x 2> precision.err; then fail "--episodes x accepted"; fi

# Without selection the job delivers the last policy.
"$train" --seed 5 --stage1 2000 --stage2 2000 --select-every 0 --episodes 2 --quiet \
    --out last.cac --metrics last.csv > last.out
# One metrics row per progress call (every 1000 steps of each stage), under a header.
head -1 last.csv | grep -q '^stage,env_steps,gradient_steps,episodes,recent_safe_rate,' ||
    fail "metrics CSV has no header"
[ "$(wc -l < last.csv)" -eq 5 ] || fail "expected 4 metrics rows"
[ "$(cut -d, -f1 last.csv | sort | uniq -c | awk '{print $1}' | tr '\n' ' ')" = "2 2 1 " ] ||
    fail "expected 2 rows per stage"
grep -q '^after stage 2: ' last.out || fail "no final evaluation without selection"
if grep -q 'selected' last.out; then fail "selection ran with --select-every 0"; fi
echo "PASS"
