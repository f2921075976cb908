# docs/fidelity.md §19.5 (issue 24): the weekday 13:00 hour, new seeds 6-10 (not used for choosing): the baseline, §19's rule (Θ 1.75, worth 0.5, 240 s idle) and the best weekday setting of the seeds 1-2 screens (Θ 2, worth 0.5, 360 s idle).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan-weekday13.sumocfg --seeds 5 --set scenario.seed=6 --workers 2 --out sweeps/i24d-weekday-seeds6-10 \
 --variant "baseline:technique=none" \
 --variant "mi240_t175_rw05:$D,theta=1.75,$C,$J,$RW,anticipation.reposition_min_idle_s=240" \
 --variant "mi360_t2_rw05:$D,theta=2.0,$C,$J,$RW,anticipation.reposition_min_idle_s=360"
python -m sumo_ridepool doc-tables --store sweeps/i24d-weekday-seeds6-10 docs/sweeps/i24d-weekday-seeds6-10
# CPU (/usr/bin/time): 1096.25 s user + 32.76 s system, 22:29.20 wall
