#!/usr/bin/env bash
# shield_auv's pairs and --nominal on the shipped certificate: the counts of layouts that
# only one run collided on agree with the two collision rates; a certificate in front of its
# own policy changes no command (the shield's segment from the policy's action to the
# nominal one is a point, and the shield's policy action is the one cac_agent_act gives);
# a nominal agent of another auv_pool, or a missing file, is refused.
#
# usage: test_shield_auv.sh SHIELD_AUV MODELS_DIR WORK_DIR
set -euo pipefail

shield=$1
models=$2
cert=$models/auv_pool_previous_scan.cac
layouts=40

source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
enter_fresh_dir "$3"

# Prints "unshielded_collisions shielded_collisions only_unshielded only_shielded changed%"
# of a shield_auv output (collisions as layout counts).
summary() {
    awk -v n=$layouts '
        /unshielded:/ { u = $5 } /shielded:   / { s = $5; c = $9 }
        /only the unshielded/ { ou = $8; os = $12 }
        END { sub(/%/, "", u); sub(/%/, "", s); sub(/;/, "", ou); sub(/%/, "", c)
              printf "%d %d %d %d %s\n", u * n / 100 + 0.5, s * n / 100 + 0.5, ou, os, c }' "$1"
}

"$shield" "$cert" --env-options previous_scan=15 --layouts $layouts > pursuit.out
cat pursuit.out
grep -q '^pursuit on 40 auv_pool layouts' pursuit.out || fail "no pursuit header"
read -r u s ou os changed < <(summary pursuit.out)
[ $((u - s)) -eq $((ou - os)) ] && [ "$ou" -le "$u" ] && [ "$os" -le "$s" ] ||
    fail "pairs $ou/$os disagree with collisions $u/$s"
[ "$ou" -gt 0 ] || fail "the shield took no collision from pursuit"

"$shield" "$cert" --env-options previous_scan=15 --layouts $layouts --nominal "$cert" > self.out
cat self.out
[ "$(head -1 self.out)" = "$cert on 40 auv_pool layouts (seed 5001):" ] || fail "no nominal header"
read -r u2 s2 ou2 os2 changed2 < <(summary self.out)
[ "$u2" -eq "$s2" ] && [ "$ou2" -eq 0 ] && [ "$os2" -eq 0 ] || fail "the shield changed its own policy"
[ "$changed2" = "0.0" ] || fail "the shield changed $changed2% of its own policy's commands"
[ "$(grep -c 'success' self.out)" -eq 2 ] || fail "expected two result lines"

status=0
"$shield" "$cert" --env-options previous_scan=15 --nominal "$models/auv_pool.cac" \
    2> other.err || status=$?
cat other.err
[ "$status" -eq 1 ] || fail "another auv_pool's nominal agent: exit $status, expected 1"
grep -q -- "--nominal .*auv_pool.cac: not an agent of this auv_pool" other.err ||
    fail "the refusal does not name --nominal"
status=0
"$shield" "$cert" --env-options previous_scan=15 --nominal missing.cac 2> missing.err || status=$?
[ "$status" -eq 1 ] && grep -q -- "--nominal missing.cac could not be loaded" missing.err ||
    fail "a missing nominal file: exit $status"
echo "shield_auv pairs and --nominal: ok"
