# docs/fidelity.md §19 (issue 24): the coverage reach with larger Θ, seeds 1-2 (screen); no baseline (docs/sweeps/manhattan-idle-seeds1-5 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 2 --out sweeps/i24c-screen2 \
 --variant "cov600_t2_rw05:$D,theta=2.0,$C,$J,$RW,anticipation.deficit_reach_s=600" \
 --variant "cov600_t3_rw05:$D,theta=3.0,$C,$J,$RW,anticipation.deficit_reach_s=600" \
 --variant "cov600_t5_rw05:$D,theta=5.0,$C,$J,$RW,anticipation.deficit_reach_s=600" \
 --variant "cov450_t25_rw05:$D,theta=2.5,$C,$J,$RW,anticipation.deficit_reach_s=450"
python -m sumo_ridepool doc-tables --store sweeps/i24c-screen2 docs/sweeps/i24c-screen2
# CPU (/usr/bin/time): 236.55 s user + 33.11 s system, 6:02.16 wall
