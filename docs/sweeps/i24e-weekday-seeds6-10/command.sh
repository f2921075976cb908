# docs/fidelity.md §19.6 (issue 24): the weekday 13:00 hour, new seeds 6-10 (not used for choosing): the best of the seeds 1-2 screen (docs/sweeps/i24e-weekday-screen), §19's rule with rejected origins worth 1.0 within 450 s (anticipation.rebalance_max_s). No baseline (docs/sweeps/i24d-weekday-seeds6-10 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
M="anticipation.reposition_min_idle_s=240"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan-weekday13.sumocfg --seeds 5 --set scenario.seed=6 --workers 2 --out sweeps/i24e-weekday-seeds6-10 \
 --variant "mi240_t175_rw1_o450:$D,theta=1.75,$C,$J,anticipation.rebalance_worth=1.0,$M,anticipation.rebalance_max_s=450"
python -m sumo_ridepool doc-tables --store sweeps/i24e-weekday-seeds6-10 docs/sweeps/i24e-weekday-seeds6-10
# CPU (/usr/bin/time): 217.94 s user + 9.20 s system, 3:32.40 wall
