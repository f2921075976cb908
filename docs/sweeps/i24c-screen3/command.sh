# docs/fidelity.md §19 (issue 24): moves only for vehicles idle at least 1-2 epochs, seeds 1-2 (screen); no baseline (docs/sweeps/manhattan-idle-seeds1-5 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 2 --out sweeps/i24c-screen3 \
 --variant "mi60_t15_rw05:$D,theta=1.5,$C,$J,$RW,anticipation.reposition_min_idle_s=60" \
 --variant "mi120_t15_rw05:$D,theta=1.5,$C,$J,$RW,anticipation.reposition_min_idle_s=120" \
 --variant "mi120_t2_rw05:$D,theta=2.0,$C,$J,$RW,anticipation.reposition_min_idle_s=120" \
 --variant "mi60_t1:$D,theta=1.0,$C,$J,anticipation.reposition_min_idle_s=60"
python -m sumo_ridepool doc-tables --store sweeps/i24c-screen3 docs/sweeps/i24c-screen3
# CPU (/usr/bin/time): 169.95 s user + 7.63 s system, 3:51.51 wall
