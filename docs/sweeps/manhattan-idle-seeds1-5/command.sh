# docs/fidelity.md §14-15: Manhattan 2013-01-01 (shipped 30 min, 1,000 x 3), seeds 1-5.
# Run (issue 24b) at commit f73ab07 (+ uncommitted docs tooling; a325741 for the later runs),
# nice'd, 2 workers, load average 5-11: 22 min 44 s wall, 977 s CPU (user + system).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 5 --workers 2 --out sweeps/manhattan-idle-seeds1-5 \
 --variant "baseline:technique=none" \
 --variant "adaptive_ln6:technique=rewards,rate=gen_b,node=ln,theta=6.0,anticipation.adaptive=true" \
 --variant "adaptive_in01:technique=rewards,rate=gen_b,node=in,theta=0.1,anticipation.adaptive=true" \
 --variant "idle_s1:technique=rewards,rate=gen_s,theta=1.0,$I" \
 --variant "idle_s03:technique=rewards,rate=gen_s,theta=0.3,$I" \
 --variant "idle_s3:technique=rewards,rate=gen_s,theta=3.0,$I" \
 --variant "idle_s1_adaptive:technique=rewards,rate=gen_s,theta=1.0,$I,anticipation.adaptive=true"
python -m sumo_ridepool doc-tables --store sweeps/manhattan-idle-seeds1-5 docs/sweeps/manhattan-idle-seeds1-5
