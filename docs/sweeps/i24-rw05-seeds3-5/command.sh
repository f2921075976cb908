# docs/fidelity.md §18.2 (issue 24): the best goal candidate of the seeds 1-2 screens (Θ 1.5, rebalance_worth 0.5), seeds 3-5; no baseline (docs/sweeps/manhattan-idle-seeds1-5 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 3 --set scenario.seed=3 --workers 1 --out sweeps/i24-rw05-seeds3-5 \
 --variant "def15_joint_rw05:$D,theta=1.5,$C,$J,anticipation.rebalance_worth=0.5"
python -m sumo_ridepool doc-tables --store sweeps/i24-rw05-seeds3-5 docs/sweeps/i24-rw05-seeds3-5
# CPU (/usr/bin/time): 160.55 s user + 6.58 s system, 5:41.54 wall
