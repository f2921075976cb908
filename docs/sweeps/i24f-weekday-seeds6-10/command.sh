# docs/fidelity.md §19.7 (issue 24): the weekday 13:00 hour, new seeds 6-10 (not used for choosing): the best of the seeds 1-2 screen (docs/sweeps/i24f-weekday-screen), §19's rule (Θ 1.75, worth 0.5) with 360 s idle on the anticipatory targets only (anticipation.reposition_min_idle_scope = "anticipatory"). No baseline (docs/sweeps/i24d-weekday-seeds6-10 pairs, §19's rule beside it).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
S="anticipation.reposition_min_idle_scope=anticipatory"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan-weekday13.sumocfg --seeds 5 --set scenario.seed=6 --workers 2 --out sweeps/i24f-weekday-seeds6-10 \
 --variant "mi360a_t175_rw05:$D,theta=1.75,$C,$J,$RW,anticipation.reposition_min_idle_s=360,$S"
python -m sumo_ridepool doc-tables --store sweeps/i24f-weekday-seeds6-10 docs/sweeps/i24f-weekday-seeds6-10
# CPU (/usr/bin/time): 240.39 s user + 9.80 s system, 3:45.01 wall
