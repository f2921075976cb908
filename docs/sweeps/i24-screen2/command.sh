# docs/fidelity.md §17.1 (issue 24): screening round 2, seeds 1-2 (baseline in i24-screen); commit 702e8bc/19d1022.
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 2 --out sweeps/i24-screen2 \
 --variant "def15_joint:$D,theta=1.5,$C,$J" \
 --variant "def2_joint:$D,theta=2.0,$C,$J" \
 --variant "def2_joint_rw2:$D,theta=2.0,$C,$J,anticipation.rebalance_worth=2.0" \
 --variant "def2_joint_b6:$D,theta=2.0,$C,$J,anticipation.move_budget_per_h=6"
python -m sumo_ridepool doc-tables --store sweeps/i24-screen2 docs/sweeps/i24-screen2
