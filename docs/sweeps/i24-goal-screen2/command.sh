# docs/fidelity.md §18 (issue 24): more candidates for the full goal (rebalance_worth, κ), seeds 1-2; no baseline (docs/sweeps/manhattan-idle-seeds1-5 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 1 --out sweeps/i24-goal-screen2 \
 --variant "def15_joint_rw05:$D,theta=1.5,$C,$J,anticipation.rebalance_worth=0.5" \
 --variant "def125_joint_k2:$D,theta=1.25,$C,$J,anticipation.deficit_per_vehicle=2" \
 --variant "def125_joint_rw0:$D,theta=1.25,$C,$J,anticipation.rebalance_worth=0"
python -m sumo_ridepool doc-tables --store sweeps/i24-goal-screen2 docs/sweeps/i24-goal-screen2
# CPU (/usr/bin/time): 324.90 s user + 11.82 s system, 10:58.25 wall
