# docs/fidelity.md §19 (issue 24): differently shaped values, seeds 1-2 (screen); no baseline (docs/sweeps/manhattan-idle-seeds1-5 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 2 --out sweeps/i24c-screen \
 --variant "cov300_t1:$D,theta=1.0,$C,$J,anticipation.deficit_reach_s=300" \
 --variant "cov300_t15_rw05:$D,theta=1.5,$C,$J,$RW,anticipation.deficit_reach_s=300" \
 --variant "cov600_t15_rw05:$D,theta=1.5,$C,$J,$RW,anticipation.deficit_reach_s=600" \
 --variant "mw03_t15_rw05:$D,theta=1.5,$C,$J,$RW,anticipation.deficit_min_worth=0.3" \
 --variant "def1_joint_rr:$D,theta=1.0,$C,$J,anticipation.route_rewards=true"
python -m sumo_ridepool doc-tables --store sweeps/i24c-screen docs/sweeps/i24c-screen
# CPU (/usr/bin/time): 296.55 s user + 43.93 s system, 9:09.60 wall
