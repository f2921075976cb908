# docs/fidelity.md §18.2 (issue 24): Θ 1.5, rebalance_worth 0.5 on the synthetic weekday 13:00 hour, seeds 1-5 (not used for choosing); no baseline (docs/sweeps/i24-weekday13 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan-weekday13.sumocfg --seeds 5 --workers 2 --out sweeps/i24-rw05-weekday13 \
 --variant "def15_joint_rw05:$D,theta=1.5,$C,$J,anticipation.rebalance_worth=0.5"
python -m sumo_ridepool doc-tables --store sweeps/i24-rw05-weekday13 docs/sweeps/i24-rw05-weekday13
# CPU (/usr/bin/time): 296.99 s user + 9.00 s system, 5:35.58 wall
