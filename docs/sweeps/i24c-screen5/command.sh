# docs/fidelity.md §19 (issue 24): minimum idle times of 4-6 epochs with a larger Θ, seeds 1-2 (screen); no baseline (docs/sweeps/manhattan-idle-seeds1-5 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 2 --out sweeps/i24c-screen5 \
 --variant "mi240_t175_rw05:$D,theta=1.75,$C,$J,$RW,anticipation.reposition_min_idle_s=240" \
 --variant "mi300_t2_rw05:$D,theta=2.0,$C,$J,$RW,anticipation.reposition_min_idle_s=300" \
 --variant "mi360_t2_rw05:$D,theta=2.0,$C,$J,$RW,anticipation.reposition_min_idle_s=360"
python -m sumo_ridepool doc-tables --store sweeps/i24c-screen5 docs/sweeps/i24c-screen5
# CPU (/usr/bin/time): 175.94 s user + 6.88 s system, 3:55.92 wall
