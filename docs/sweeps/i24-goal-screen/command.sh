# docs/fidelity.md §18 (issue 24): today's Θ = 0.35 on seeds 1-2 (its seeds 3-5: i24-budget-seeds3-5) and candidates for the full goal, seeds 1-2; no baseline (docs/sweeps/manhattan-idle-seeds1-5 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 1 --out sweeps/i24-goal-screen \
 --variant "idle_s035:technique=rewards,rate=gen_s,theta=0.35,$I" \
 --variant "def12_joint_h3:$D,theta=1.2,anticipation.commit_moves=true,anticipation.hysteresis_usd=0.3,$J" \
 --variant "def125_joint_rw05:$D,theta=1.25,$C,$J,anticipation.rebalance_worth=0.5" \
 --variant "def125_joint_z300:$D,theta=1.25,$C,$J,anticipation.deficit_zone_s=300" \
 --variant "def1_joint_k2:$D,theta=1.0,$C,$J,anticipation.deficit_per_vehicle=2" \
 --variant "def1_joint_hz900:$D,theta=1.0,$C,$J,anticipation.deficit_horizon_s=900"
python -m sumo_ridepool doc-tables --store sweeps/i24-goal-screen docs/sweeps/i24-goal-screen
# CPU (/usr/bin/time): 581.72 s user + 25.23 s system, 20:30.38 wall
