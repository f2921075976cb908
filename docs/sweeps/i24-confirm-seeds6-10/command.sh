# docs/fidelity.md §17.3 (issue 24): new seeds 6-10 (not used for choosing).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 5 --set scenario.seed=6 --workers 2 --out sweeps/i24-confirm-seeds6-10 \
 --variant "baseline:technique=none" \
 --variant "def1_joint:$D,theta=1.0,$C,$J"
python -m sumo_ridepool doc-tables --store sweeps/i24-confirm-seeds6-10 docs/sweeps/i24-confirm-seeds6-10
