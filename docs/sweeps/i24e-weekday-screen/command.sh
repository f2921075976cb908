# docs/fidelity.md §19.6 (issue 24): the weekday 13:00 hour, seeds 1-2 (already used by §19.4-19.5's exploration; these choose): a reach for the moves to rejected origins (anticipation.rebalance_max_s) on §19's rule (240 s idle, commit, joint): Θ 3 with the 180 s anticipatory reach and origins within 600 / 400 s; Θ 1.75 with origins worth 1.0 within 450 s; Θ 2 with origins worth 0.75 (the $1.50 of Θ 3) and the 180 s reach, within 450 s. No baseline (docs/sweeps/i24-weekday13 pairs).
I="anticipation.idle_reposition=true,anticipation.route_rewards=false"
D="technique=rewards,rate=gen_b,anticipation.value=deficit,$I"
C="anticipation.commit_moves=true,anticipation.hysteresis_usd=0.1"
J="anticipation.joint_rebalance=true"
M="anticipation.reposition_min_idle_s=240"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan-weekday13.sumocfg --seeds 2 --workers 2 --out sweeps/i24e-weekday-screen \
 --variant "mi240_t3_rw05_r180_o600:$D,theta=3.0,$C,$J,anticipation.rebalance_worth=0.5,$M,anticipation.reposition_max_s=180,anticipation.rebalance_max_s=600" \
 --variant "mi240_t3_rw05_r180_o400:$D,theta=3.0,$C,$J,anticipation.rebalance_worth=0.5,$M,anticipation.reposition_max_s=180,anticipation.rebalance_max_s=400" \
 --variant "mi240_t175_rw1_o450:$D,theta=1.75,$C,$J,anticipation.rebalance_worth=1.0,$M,anticipation.rebalance_max_s=450" \
 --variant "mi240_t2_rw075_r180_o450:$D,theta=2.0,$C,$J,anticipation.rebalance_worth=0.75,$M,anticipation.reposition_max_s=180,anticipation.rebalance_max_s=450"
python -m sumo_ridepool doc-tables --store sweeps/i24e-weekday-screen docs/sweeps/i24e-weekday-screen
# CPU (/usr/bin/time): 407.95 s user + 14.76 s system, 7:49.24 wall
