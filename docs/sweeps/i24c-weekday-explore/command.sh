# docs/fidelity.md §19 (issue 24): exploratory, longer minimum idle times on the weekday 13:00 hour, seeds 1-2 (after the goal table was fixed; chose nothing); no baseline (docs/sweeps/i24-weekday13 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
RW="anticipation.rebalance_worth=0.5"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan-weekday13.sumocfg --seeds 2 --workers 2 --out sweeps/i24c-weekday-explore \
 --variant "mi360_t2_rw05:$D,theta=2.0,$C,$J,$RW,anticipation.reposition_min_idle_s=360" \
 --variant "mi480_t2_rw05:$D,theta=2.0,$C,$J,$RW,anticipation.reposition_min_idle_s=480"
python -m sumo_ridepool doc-tables --store sweeps/i24c-weekday-explore docs/sweeps/i24c-weekday-explore
# CPU (/usr/bin/time): 93.57 s user + 3.98 s system, 2:02.26 wall
