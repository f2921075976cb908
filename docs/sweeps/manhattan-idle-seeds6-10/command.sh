# docs/fidelity.md §15: Manhattan 2013-01-01 (shipped 30 min, 1,000 x 3), new seeds 6-10.
# Run (issue 24b) at commit a325741 / 5b2272d (+ uncommitted docs edits), nice'd, 2 workers,
# load average 8-10: 15 min 20 s wall, 624 s CPU (user + system, as /usr/bin/time counts it).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 5 --set scenario.seed=6 --workers 2 \
 --out sweeps/manhattan-idle-seeds6-10 --variant "baseline:technique=none" \
 --variant "idle_s1:technique=rewards,rate=gen_s,theta=1.0,$I" \
 --variant "idle_s1_adaptive:technique=rewards,rate=gen_s,theta=1.0,$I,anticipation.adaptive=true"
python -m sumo_ridepool doc-tables --store sweeps/manhattan-idle-seeds6-10 docs/sweeps/manhattan-idle-seeds6-10
