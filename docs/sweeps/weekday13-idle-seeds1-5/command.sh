# docs/fidelity.md §15: the synthetic weekday 13:00 hour (manhattan-weekday13, 1,000 x 3), seeds 1-5.
# Run (issue 24b) at commit 5b2272d / 1e8d2e3 (+ uncommitted docs edits), nice'd, 2 workers,
# load average 9-11: 25 min 58 s wall, 964 s CPU (user + system, as /usr/bin/time counts it).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
python -m sumo_ridepool sweep scenarios/manhattan-weekday13.sumocfg --seeds 5 --workers 2 \
 --out sweeps/weekday13-idle-seeds1-5 --variant "baseline:technique=none" \
 --variant "idle_s1:technique=rewards,rate=gen_s,theta=1.0,$I"
python -m sumo_ridepool doc-tables --store sweeps/weekday13-idle-seeds1-5 docs/sweeps/weekday13-idle-seeds1-5
