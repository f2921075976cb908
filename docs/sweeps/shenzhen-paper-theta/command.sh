# docs/results.md, "Shenzhen in the paper's regime": scenarios/shenzhen-paper.sumocfg
# (build.speed_factor = 0.5), the paper's rewards Gen_B LN at Theta = 2, 4, 6, seeds 1-5.
# Run (issue 24b) at commit 1e8d2e3 / eaa9d51 (+ uncommitted docs edits), nice'd, 2 workers,
# load average 10-11: 9 min 12 s wall, 322 s CPU (user + system, as /usr/bin/time counts it).
python -m sumo_ridepool sweep scenarios/shenzhen-paper.sumocfg --seeds 5 --workers 2 --out sweeps/shenzhen-paper-theta \
 --variant "baseline:technique=none" \
 --variant "genb_ln_t2:technique=rewards,rate=gen_b,node=ln,theta=2.0" \
 --variant "genb_ln_t4:technique=rewards,rate=gen_b,node=ln,theta=4.0" \
 --variant "genb_ln_t6:technique=rewards,rate=gen_b,node=ln,theta=6.0"
python -m sumo_ridepool doc-tables --store sweeps/shenzhen-paper-theta docs/sweeps/shenzhen-paper-theta
