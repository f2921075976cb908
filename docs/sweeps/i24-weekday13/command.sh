# docs/fidelity.md §17.4 (issue 24): synthetic weekday 13:00 hour, seeds 1-5 (not used for choosing).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan-weekday13.sumocfg --seeds 5 --workers 2 --out sweeps/i24-weekday13 \
 --variant "baseline:technique=none" \
 --variant "def1_joint:$D,theta=1.0,$C,$J"
python -m sumo_ridepool doc-tables --store sweeps/i24-weekday13 docs/sweeps/i24-weekday13
