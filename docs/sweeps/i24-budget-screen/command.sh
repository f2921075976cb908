# docs/fidelity.md §18 (issue 24): VHT-budget screen on seeds 1-2 (no baseline: the stored baseline of docs/sweeps/manhattan-idle-seeds1-5 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 2 --out sweeps/i24-budget-screen \
 --variant "idle_s015:technique=rewards,rate=gen_s,theta=0.15,$I" \
 --variant "idle_s045:technique=rewards,rate=gen_s,theta=0.45,$I" \
 --variant "idle_s18:technique=rewards,rate=gen_s,theta=1.8,$I" \
 --variant "def075_joint:$D,theta=0.75,$C,$J" \
 --variant "def09_joint:$D,theta=0.9,$C,$J" \
 --variant "def11_joint:$D,theta=1.1,$C,$J" \
 --variant "def11_joint_h3:$D,theta=1.1,anticipation.commit_moves=true,anticipation.hysteresis_usd=0.3,$J" \
 --variant "def125_joint_r300:$D,theta=1.25,$C,$J,anticipation.reposition_max_s=300" \
 --variant "def125_joint_b2:$D,theta=1.25,$C,$J,anticipation.move_budget_per_h=2"
python -m sumo_ridepool doc-tables --store sweeps/i24-budget-screen docs/sweeps/i24-budget-screen
# CPU (/usr/bin/time): 687.52 s user + 31.04 s system, 10:36.27 wall
