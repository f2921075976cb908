# docs/fidelity.md §19 (issue 24): the same setting on the synthetic weekday 13:00 hour, seeds 1-5 (not used for choosing); no baseline (docs/sweeps/i24-weekday13 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan-weekday13.sumocfg --seeds 5 --workers 1 --out sweeps/i24c-mi240-weekday13 \
 --variant "mi240_t175_rw05:$D,theta=1.75,$C,$J,$RW,anticipation.reposition_min_idle_s=240"
python -m sumo_ridepool doc-tables --store sweeps/i24c-mi240-weekday13 docs/sweeps/i24c-mi240-weekday13
# CPU (/usr/bin/time): 142.09 s user + 6.18 s system, 6:03.63 wall
