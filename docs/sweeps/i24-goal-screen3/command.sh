# docs/fidelity.md §18 (issue 24): rebalance_worth 0-0.25 with Θ 1.35-1.5, seeds 1-2; no baseline (docs/sweeps/manhattan-idle-seeds1-5 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 1 --out sweeps/i24-goal-screen3 \
 --variant "def15_joint_rw0:$D,theta=1.5,$C,$J,anticipation.rebalance_worth=0" \
 --variant "def135_joint_rw025:$D,theta=1.35,$C,$J,anticipation.rebalance_worth=0.25"
python -m sumo_ridepool doc-tables --store sweeps/i24-goal-screen3 docs/sweeps/i24-goal-screen3
# CPU (/usr/bin/time): 219.72 s user + 9.34 s system, 8:34.16 wall
