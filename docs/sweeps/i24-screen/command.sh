# docs/fidelity.md §17.1 (issue 24): screening, Manhattan 2013-01-01 shipped 30 min, seeds 1-2; nice'd, 2 workers, load average 7-9; commit 19d1022 (first 10 runs: its working tree before the commit).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --workers 2 --out sweeps/i24-screen \
 --variant "baseline:technique=none" \
 --variant "idle_s1:technique=rewards,rate=gen_s,theta=1.0,$I" \
 --variant "idle_s1_commit:technique=rewards,rate=gen_s,theta=1.0,$I,$C" \
 --variant "def1:$D,theta=1.0,$C" \
 --variant "def2:$D,theta=2.0,$C" \
 --variant "def1_joint:$D,theta=1.0,$C,anticipation.joint_rebalance=true" \
 --variant "def1_h300:$D,theta=1.0,$C,anticipation.deficit_horizon_s=300" \
 --variant "def_ln1:technique=rewards,rate=gen_b,node=ln,theta=1.0,anticipation.value=deficit"
python -m sumo_ridepool doc-tables --store sweeps/i24-screen docs/sweeps/i24-screen
