# docs/fidelity.md §18 (issue 24): the VHT-budget settings chosen on seeds 1-2 (i24-budget-screen), seeds 3-5; no baseline (docs/sweeps/manhattan-idle-seeds1-5 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 3 --set scenario.seed=3 --workers 1 --out sweeps/i24-budget-seeds3-5 \
 --variant "idle_s015:technique=rewards,rate=gen_s,theta=0.15,$I" \
 --variant "idle_s035:technique=rewards,rate=gen_s,theta=0.35,$I" \
 --variant "idle_s18:technique=rewards,rate=gen_s,theta=1.8,$I" \
 --variant "def075_joint:$D,theta=0.75,$C,$J" \
 --variant "def09_joint:$D,theta=0.9,$C,$J" \
 --variant "def11_joint:$D,theta=1.1,$C,$J" \
 --variant "def11_joint_h3:$D,theta=1.1,anticipation.commit_moves=true,anticipation.hysteresis_usd=0.3,$J"
python -m sumo_ridepool doc-tables --store sweeps/i24-budget-seeds3-5 docs/sweeps/i24-budget-seeds3-5
# CPU (/usr/bin/time): 1068.77 s user + 46.95 s system, 37:26.82 wall
