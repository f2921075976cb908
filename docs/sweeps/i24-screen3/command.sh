# docs/fidelity.md §17.1 (issue 24): screening round 3, seeds 1-2 (baseline in i24-screen).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 2 --out sweeps/i24-screen3 \
 --variant "def125_joint:$D,theta=1.25,$C,$J" \
 --variant "def15_joint_h3:$D,theta=1.5,anticipation.commit_moves=true,anticipation.hysteresis_usd=0.3,$J"
python -m sumo_ridepool doc-tables --store sweeps/i24-screen3 docs/sweeps/i24-screen3
