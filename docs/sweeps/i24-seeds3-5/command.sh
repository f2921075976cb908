# docs/fidelity.md §17.2 (issue 24): seeds 3-5 completing seeds 1-5 with i24-screen/i24-screen3.
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 3 --set scenario.seed=3 --workers 2 --out sweeps/i24-seeds3-5 \
 --variant "baseline:technique=none" \
 --variant "idle_s1:technique=rewards,rate=gen_s,theta=1.0,$I" \
 --variant "def1_joint:$D,theta=1.0,$C,$J" \
 --variant "def125_joint:$D,theta=1.25,$C,$J"
python -m sumo_ridepool doc-tables --store sweeps/i24-seeds3-5 docs/sweeps/i24-seeds3-5
