# docs/results.md, issue 21 fifth session: max_vehicles_per_request 30 -> 10 at 8x (4,000 x 6, meso, the hour of 8x's first 900 s), seeds 1-3;
# baseline (base8, the fourth session's HOUR8X_SET) in docs/sweeps/i21-8x-routetasks. Request table and COMMON as in docs/sweeps/i21-8x-routetasks/command.sh.
T=$PWD/runs/i21s4/manhattan-hour-9798-seed1.requests.parquet
COMMON="--set fleet.size=4000 --set fleet.capacity=6 --set requests.scale=8 --set sumo.mesosim=true --set dispatcher.name=rtv --set dispatcher.ilp_max_columns_per_vehicle=8 --set dispatcher.mip_rel_gap=0.01 --set dispatcher.ilp_lp_start=true --set dispatcher.exhaustive_max_stops=8 --set dispatcher.time_limit_s=600 --set scenario.horizon_s=900 --set requests.file=$T"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 3 --workers 2 $COMMON --set 'build.recipe=""' --out runs/i21s5/B \
 --variant "k10:dispatcher.max_vehicles_per_request=10"
python -m sumo_ridepool doc-tables --store runs/i21s5/B docs/sweeps/i21-8x-k10
python benchmarks/sweep_dispatch_cpu.py runs/i21s5/A runs/i21s5/B --baseline base8 --until-s 900 --counts n_route_tasks n_trips n_rv_edges trip_budget_hits
# CPU (/usr/bin/time): 307.50 s user + 8.97 s system, 7:37.27 wall (3 runs, two at a time; load average 5.3 at the start, 5.0 at the end)
