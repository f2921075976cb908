# docs/fidelity.md §19.5 (issue 24): the weekday 13:00 hour, seeds 1-2 (already used by §19's exploration; these choose), the chosen rule of §19 with a shorter reach of the anticipatory moves (reposition_max_s; the rejected origins keep any distance) or a per-vehicle order budget per hour; no baseline (docs/sweeps/i24-weekday13 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
M="anticipation.reposition_min_idle_s=240"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan-weekday13.sumocfg --seeds 2 --workers 2 --out sweeps/i24d-weekday-screen \
 --variant "mi240_t175_rw05_r300:$D,theta=1.75,$C,$J,$RW,$M,anticipation.reposition_max_s=300" \
 --variant "mi240_t175_rw05_r180:$D,theta=1.75,$C,$J,$RW,$M,anticipation.reposition_max_s=180" \
 --variant "mi240_t175_rw05_b1:$D,theta=1.75,$C,$J,$RW,$M,anticipation.move_budget_per_h=1" \
 --variant "mi240_t3_rw05_r180:$D,theta=3.0,$C,$J,$RW,$M,anticipation.reposition_max_s=180"
python -m sumo_ridepool doc-tables --store sweeps/i24d-weekday-screen docs/sweeps/i24d-weekday-screen
# CPU (/usr/bin/time): 329.62 s user + 10.59 s system, 7:12.91 wall
