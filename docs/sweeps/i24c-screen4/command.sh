# docs/fidelity.md §19 (issue 24): longer minimum idle times, and the deficit's rate memory, seeds 1-2 (screen); no baseline (docs/sweeps/manhattan-idle-seeds1-5 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 1 --out sweeps/i24c-screen4 \
 --variant "mi240_t15_rw05:$D,theta=1.5,$C,$J,$RW,anticipation.reposition_min_idle_s=240" \
 --variant "mi180_t175_rw05:$D,theta=1.75,$C,$J,$RW,anticipation.reposition_min_idle_s=180" \
 --variant "mi120_t125_rw05:$D,theta=1.25,$C,$J,$RW,anticipation.reposition_min_idle_s=120" \
 --variant "ema30_t15_rw05:$D,theta=1.5,$C,$J,$RW,anticipation.deficit_ema_epochs=30"
python -m sumo_ridepool doc-tables --store sweeps/i24c-screen4 docs/sweeps/i24c-screen4
# CPU (/usr/bin/time): 255.07 s user + 9.28 s system, 10:39.66 wall
