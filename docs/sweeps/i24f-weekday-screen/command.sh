# docs/fidelity.md §19.7 (issue 24): the weekday 13:00 hour, seeds 1-2 (already used by §19.4-19.6's exploration; these choose): the minimum idle time on the anticipatory targets only (anticipation.reposition_min_idle_scope = "anticipatory"; fresh vehicles may take a rejected origin of the joint assignment): §19's rule (Θ 1.75, worth 0.5, 240 s idle) with the scope; the same with 360 s idle; the same with origins within 450 s (rebalance_max_s). No baseline (docs/sweeps/i24-weekday13 pairs; §19's rule: docs/sweeps/i24c-mi240-weekday13).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
S="anticipation.reposition_min_idle_scope=anticipatory"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan-weekday13.sumocfg --seeds 2 --workers 2 --out sweeps/i24f-weekday-screen \
 --variant "mi240a_t175_rw05:$D,theta=1.75,$C,$J,$RW,anticipation.reposition_min_idle_s=240,$S" \
 --variant "mi360a_t175_rw05:$D,theta=1.75,$C,$J,$RW,anticipation.reposition_min_idle_s=360,$S" \
 --variant "mi240a_t175_rw05_o450:$D,theta=1.75,$C,$J,$RW,anticipation.reposition_min_idle_s=240,$S,anticipation.rebalance_max_s=450"
python -m sumo_ridepool doc-tables --store sweeps/i24f-weekday-screen docs/sweeps/i24f-weekday-screen
# CPU (/usr/bin/time): 372.33 s user + 12.77 s system, 7:24.07 wall
