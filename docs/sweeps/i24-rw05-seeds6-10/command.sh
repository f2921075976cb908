# docs/fidelity.md §18.2 (issue 24): Θ 1.5, rebalance_worth 0.5 on new seeds 6-10 (not used for choosing); no baseline (docs/sweeps/i24-confirm-seeds6-10 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 5 --set scenario.seed=6 --workers 2 --out sweeps/i24-rw05-seeds6-10 \
 --variant "def15_joint_rw05:$D,theta=1.5,$C,$J,anticipation.rebalance_worth=0.5"
python -m sumo_ridepool doc-tables --store sweeps/i24-rw05-seeds6-10 docs/sweeps/i24-rw05-seeds6-10
# CPU (/usr/bin/time): 208.09 s user + 6.61 s system, 4:03.00 wall
