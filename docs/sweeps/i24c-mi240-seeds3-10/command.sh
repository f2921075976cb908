# docs/fidelity.md §19 (issue 24): the best of the seeds 1-2 screens (Θ 1.75, worth 0.5, moves only after 240 s idle), seeds 3-10 (3-5 complete seeds 1-5; 6-10 new, not used for choosing); no baseline (docs/sweeps/manhattan-idle-seeds1-5 and i24-confirm-seeds6-10 pair).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 8 --set scenario.seed=3 --workers 1 --out sweeps/i24c-mi240-seeds3-10 \
 --variant "mi240_t175_rw05:$D,theta=1.75,$C,$J,$RW,anticipation.reposition_min_idle_s=240"
python -m sumo_ridepool doc-tables --store sweeps/i24c-mi240-seeds3-10 docs/sweeps/i24c-mi240-seeds3-10
# CPU (/usr/bin/time): 162.57 s user + 7.56 s system, 6:48.99 wall
